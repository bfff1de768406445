# Pendulum testbed of the specification (Table 5): swings in a vertical plane and hits the
# head dummy at the bottom of its swing, about 1.4 m/s after release from 26° off vertical.
# The extra mass on the proximal link is 0, 0.9 or 2.7 kg; this file uses 0.9 kg.
# A ROS 2 parameter file: `--ros-args --params-file` gives these values to every node
# (`/**`) as dotted parameters (arm.m1, ...); `safe-linkage --scenario` reads it too.
/**:
  ros__parameters:
    name: testbed
    description: Pendulum testbed, vertical plane, 12 mm polyurethane cover, 0.9 kg extra mass.
    arm:
      m1: 1.25
      m2: 0.75
      l1: 0.46
      l2: 0.26
      payload: 0.0
      proximal_mass: 0.9
      proximal_mass_position: 0.41
      plane: vertical
    head:
      mass: 3.25
      neck_stiffness: 460.0
      neck_damping: 11.6
      skull_stiffness: 2.0e+6
    cover:
      thickness: 0.012
      area: 4.0e-4
    linkage:
      spring_stiffness: 44.0e+3
      radius: 0.028
      preload: 0.005
      max_preload: 0.060
      structural_stiffness: 7.4e+4
      damping: 1.0
      locked: false
    impact:
      speed: 1.4
      duration: 0.1
