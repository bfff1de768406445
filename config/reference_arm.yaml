# Reference arm of the specification (Table 2): two 3 kg, 0.35 m links in a horizontal
# plane, a 3.25 kg head dummy, a 10 mm polyurethane cover, 2 m/s impact.
# A ROS 2 parameter file: `--ros-args --params-file` gives these values to every node
# (`/**`) as dotted parameters (arm.m1, ...); `safe-linkage --scenario` reads it too.
/**:
  ros__parameters:
    name: reference_arm
    description: Reference 2-link arm, horizontal plane, 2 m/s head impact, 10 mm foam cover.
    arm:
      m1: 3.0          # kg
      m2: 3.0          # kg
      l1: 0.35         # m
      l2: 0.35         # m
      payload: 0.0     # kg, at the tip
      plane: horizontal
    head:
      mass: 3.25             # kg
      neck_stiffness: 463.0  # N/m
      neck_damping: 20.8     # N·s/m
      skull_stiffness: 2.0e+6 # N/m
    cover:
      thickness: 0.010   # m
      area: 4.0e-4       # m²  (4 cm²)
    linkage:
      spring_stiffness: 44.0e+3     # N/m
      radius: 0.028                # m
      preload: 0.010               # m, x_so
      max_preload: 0.060           # m
      structural_stiffness: 7.4e+4  # N·m/rad
      damping: 1.0                 # N·m·s/rad
      locked: false
    impact:
      speed: 2.0       # m/s
      duration: 0.2    # s, long enough for the second impact
