# Copyright 2026 The safe_linkage Authors
#
# Licensed under the Apache License, Version 2.0 (the "License");
# you may not use this file except in compliance with the License.
# You may obtain a copy of the License at
#
#     http://www.apache.org/licenses/LICENSE-2.0
#
# Unless required by applicable law or agreed to in writing, software
# distributed under the License is distributed on an "AS IS" BASIS,
# WITHOUT WARRANTIES OR CONDITIONS OF ANY KIND, either express or implied.
# See the License for the specific language governing permissions and
# limitations under the License.

"""
The compiled kernel against the interpreted path it is compiled from, and its fall-backs.

Both paths run the same functions (``dynamics.equations``, the linkage's torque law, the
contact table, the integrator's step, HIC): the same IEEE-754 operations in the same order,
the same libm calls (math.sin, math.cos, pow). Neither uses numpy's SIMD kernels for them,
so AVX-512 or not (``NPY_DISABLE_CPU_FEATURES=X86_V4``) changes neither. They agree bit
for bit here; AGREE leaves room for a libm or compiler that rounds a transcendental
function an ulp (1e-16) differently, grown over the ~10³ steps of a run, and sits four
orders below the integrator's own rtol (1e-7): a wrong equation, option or step rule shows
at 1e-9 or more. The fall-backs run in real processes where numba cannot be imported or
cannot compile.
"""

import os
import subprocess
import sys

from hypothesis import given, strategies as st
import numpy as np
import pytest
from safe_linkage import load_scenario, simulate, simulate_batch
from safe_linkage.core import injury, kernel
from safe_linkage.core.errors import ParameterError
from safe_linkage.core.live import LiveSimulator, SAMPLE_FIELDS
from safe_linkage.core.motion import MotionSettings

AGREE = 1e-12
"""Relative agreement of the two paths (see the module's text)."""

pytestmark = pytest.mark.skipif(kernel.load() is None, reason='the compiled kernel is '
                                'unavailable here (numba missing or not compiling)')

# Every model option, each where it acts: the reference arm locked and free, bare skull,
# foam, the elastomer layer (Gent-Lindley, bonded on both faces and on one), the dummy's
# slide friction, the mechanical stop (spring solid), a payload, the testbed in the vertical
# plane (gravity, the axial weight and centrifugal pull on the preload, the proximal mass),
# and without those corrections.
CASES = {
    'locked': ('reference_arm', {'linkage.locked': True}),
    'free': ('reference_arm', {'linkage.preload': 0.02}),
    'no preload': ('reference_arm', {'linkage.preload': 0.0}),
    'bare skull': ('reference_arm', {'cover.thickness': 0.0, 'linkage.preload': 0.01}),
    'elastomer both': ('reference_arm', {'cover.material': 'elastomer',
                                         'cover.thickness': 0.002}),
    'elastomer one': ('reference_arm', {'cover.material': 'elastomer',
                                        'cover.thickness': 0.002, 'cover.bonded_faces': 'one'}),
    'slide friction': ('testbed', {'head.slide_friction': 5.0}),
    'spring solid': ('reference_arm', {'impact.speed': 8.0, 'linkage.preload': 0.005}),
    'payload': ('reference_arm', {'arm.payload': 1.5, 'linkage.preload': 0.03}),
    'testbed': ('testbed', {}),
    'testbed locked': ('testbed', {'linkage.locked': True}),
    'no corrections': ('testbed', {'linkage.centrifugal': False,
                                   'linkage.axial_weight': False}),
}


def scenario(name):
    base, overrides = CASES[name]
    return load_scenario(base, dict(overrides, **{'impact.duration': 0.05}))


def assert_agree(x, y, name):
    """Two samples of a quantity: the same non-finite values, the rest within AGREE."""
    assert x.shape == y.shape, name
    finite = np.isfinite(x)
    assert np.array_equal(finite, np.isfinite(y)), name
    assert np.array_equal(x[~finite], y[~finite]), name  # the threshold is inf when locked
    scale = max(float(np.max(np.abs(x[finite]), initial=0.0)), 1e-300)
    assert np.max(np.abs(x[finite] - y[finite]), initial=0.0) <= AGREE * scale, name


def assert_series_agree(a, b):
    """Every column of two time series within AGREE of that column's largest magnitude."""
    for (name, x), y in zip(a.columns().items(), b.columns().values()):
        assert_agree(x, y, name)


def assert_summaries_agree(a, b):
    da, db = a.to_dict(), b.to_dict()
    pa, pb = da.pop('pfl'), db.pop('pfl')
    for values in ((da, db), (pa, pb)):
        for key, x in values[0].items():
            y = values[1][key]
            if isinstance(x, float) and isinstance(y, float):
                assert y == pytest.approx(x, rel=AGREE, abs=1e-300), key
            else:
                assert y == x, key


@pytest.mark.parametrize('name', sorted(CASES))
def test_the_compiled_impact_is_the_interpreted_one(name):
    s = scenario(name)
    interpreted = simulate(s, kernel='numpy')
    compiled = simulate(s, kernel='compiled')
    assert (interpreted.kernel, compiled.kernel) == ('numpy', 'compiled')
    # The same step sequence: a decision flips only for an error norm within an ulp of 1.
    assert compiled.stats == interpreted.stats
    assert_series_agree(interpreted.series, compiled.series)
    assert_summaries_agree(interpreted.summary, compiled.summary)


def test_a_run_beyond_its_budget_fails_as_the_interpreted_one_does():
    from safe_linkage import SolverOptions
    from safe_linkage.core.errors import SolverError
    s = scenario('free')
    messages = []
    for kernel_name in ('numpy', 'compiled'):
        with pytest.raises(SolverError) as caught:
            simulate(s, options=SolverOptions(max_steps=100), kernel=kernel_name)
        messages.append(str(caught.value))
    assert messages[0] == messages[1]
    assert 'budget of 100 steps' in messages[1] and 'fastest time scale' in messages[1]
    with pytest.raises(SolverError, match=r'scenario 1 of the batch.*budget of 100') as caught:
        simulate_batch([s.with_overrides({'impact.duration': 0.001}), s], workers=1,
                       options=SolverOptions(max_steps=100), kernel='compiled')
    assert caught.value.member == 1


def test_the_options_act_in_the_compiled_path():
    # Each option changes the compiled result, so none is silently dropped by the kernel.
    def peak(name, **more):
        base, overrides = CASES[name]
        s = load_scenario(base, dict(overrides, **{'impact.duration': 0.05}, **more))
        return simulate(s, kernel='compiled').summary.peak_force_n

    foam = peak('free')
    assert peak('elastomer both') != pytest.approx(foam, rel=1e-3)
    assert peak('elastomer one') != pytest.approx(peak('elastomer both'), rel=1e-3)
    assert peak('testbed') != pytest.approx(peak('slide friction'), rel=1e-6)
    assert peak('testbed') != pytest.approx(peak('no corrections'), rel=1e-6)


def test_a_compiled_batch_is_each_compiled_run_and_the_lockstep_one_to_rounding():
    names = ('locked', 'free', 'bare skull', 'elastomer one', 'slide friction', 'testbed')
    scenarios = [scenario(n) for n in names]
    singles = [simulate(s, kernel='compiled') for s in scenarios]
    for workers in (1, 2):
        batch = simulate_batch(scenarios, workers=workers, keep_series=True,
                               kernel='compiled')
        for single, member in zip(singles, batch):
            assert member.kernel == 'compiled'
            assert member.stats == single.stats
            assert_series_agree(single.series, member.series)
    # The interpreted batch runs in lockstep on numpy arrays, whose SIMD sin/cos round a
    # few ulp from libm's; the stiff contact grows that over thousands of steps (1.8e-9
    # relative was seen on AVX-512): a tenth of the integrator's rtol (1e-8) bounds it.
    lockstep = simulate_batch(scenarios, workers=1, kernel='numpy')
    for single, member in zip(singles, lockstep):
        assert member.kernel == 'numpy'
        assert member.summary.peak_force_n == pytest.approx(single.summary.peak_force_n,
                                                            rel=1e-8)
        assert member.summary.hic36 == pytest.approx(single.summary.hic36, rel=1e-8)


def live_run(kernel_name):
    """Drive a live simulator through an impact with every input changing on the way."""
    s = load_scenario('reference_arm', {'linkage.preload': 0.005})
    sim = LiveSimulator(s, MotionSettings(rest_time=0.05, accel_time=0.2, cruise_time=0.1),
                        auto_cycle=False, kernel=kernel_name)
    assert sim.kernel == kernel_name
    sim.start_cycle()
    blocks = [sim.advance(0.1)]
    sim.set_target(0.02)  # the tensor motor moves at its speed limit from here
    blocks.append(sim.advance(0.5))
    sim.set_locked(True)
    blocks.append(sim.advance(0.7))
    sim.set_scenario(s.with_overrides({'arm.payload': 1.0}))
    sim.set_locked(False)
    blocks.append(sim.advance(1.2))
    return sim, np.concatenate([b.t for b in blocks]), np.concatenate([b.values for b in blocks])


def test_the_live_simulator_steps_the_compiled_kernel_as_the_interpreted_one():
    sim_i, t_i, v_i = live_run('numpy')
    sim_c, t_c, v_c = live_run('compiled')
    assert sim_i.contacts == sim_c.contacts == 1
    assert sim_c._stepper.stats() == sim_i._stepper.stats()
    assert np.array_equal(t_i, t_c)
    for name, x, y in zip(SAMPLE_FIELDS, v_i.T, v_c.T):
        assert_agree(x, y, name)


def record(seed):
    """Return a random record: time [s] and a sparse, noisy acceleration magnitude [g]."""
    rng = np.random.default_rng(seed)
    n = int(rng.integers(2, 400))
    t = np.cumsum(rng.uniform(1e-5, 2e-3, n))
    a = np.abs(rng.normal(0.0, 60.0, n)) * (rng.random(n) < 0.7)
    return t, a


@given(st.integers(0, 2 ** 32 - 1), st.sampled_from([0.036, 0.015, 0.003]))
def test_compiled_hic_is_the_numpy_one(seed, window):
    t, a = record(seed)
    with np.errstate(divide='ignore', invalid='ignore'):
        expected = injury._hic(t, a, window)
    got = kernel.load().hic(t, a, window)
    for x, y in zip(expected, got):
        assert float(y) == pytest.approx(float(x), rel=AGREE, abs=1e-300)


def test_a_bad_kernel_name_is_refused():
    s = scenario('free')
    for call in (lambda: simulate(s, kernel='fast'),
                 lambda: simulate_batch([s], kernel='gpu'),
                 lambda: LiveSimulator(s, MotionSettings(), kernel='')):
        with pytest.raises(ParameterError, match=r"kernel = .* valid range: 'auto', "
                                                 r"'compiled', 'numpy'"):
            call()


def test_the_environment_overrides_auto(monkeypatch):
    s = scenario('free')
    large = [s] * (kernel.INTERPRETED_BUDGET // 250)
    monkeypatch.setenv(kernel.KERNEL_ENV, 'numpy')
    assert {r.kernel for r in simulate_batch(large, workers=1)} == {'numpy'}
    assert simulate(s, kernel='compiled').kernel == 'compiled'  # an explicit choice stands
    monkeypatch.setenv(kernel.KERNEL_ENV, 'compiled')
    assert simulate_batch([s], workers=1)[0].kernel == 'compiled'
    monkeypatch.setenv(kernel.KERNEL_ENV, 'fast')
    with pytest.raises(ParameterError, match=r"SAFE_LINKAGE_KERNEL = 'fast' is invalid"):
        simulate(s)


def test_auto_chooses_by_the_size_of_a_batch():
    s = scenario('free')
    small = simulate_batch([s] * 3, workers=1)
    assert {r.kernel for r in small} == {'numpy'}
    # 80 impacts of 50 ms: at least 80 x 250 = 20,000 steps, the budget.
    large = simulate_batch([s] * (kernel.INTERPRETED_BUDGET // 250), workers=1)
    assert {r.kernel for r in large} == {'compiled'}


FALLBACK = """
import sys, numpy as np
from safe_linkage import load_scenario, simulate, simulate_batch
s = load_scenario('reference_arm', {'impact.duration': 0.02, 'linkage.preload': 0.02})
one = simulate(s, kernel='compiled')
many = simulate_batch([s, s], workers=1, kernel='compiled', keep_series=True)
print(one.kernel, many[0].kernel, repr(one.summary.peak_force_n),
      repr(many[1].summary.peak_force_n))
"""


def run_python(code, **env):
    return subprocess.run([sys.executable, '-c', code], capture_output=True, text=True,
                          timeout=600, env=dict(os.environ, **env))


@pytest.mark.parametrize('how, why', [
    ("sys.modules['numba'] = None\n", 'the compiled kernel is unavailable'),
    ('', 'compiling the kernel failed'),
], ids=['numba missing', 'numba not compiling'])
def test_without_a_working_numba_everything_runs_interpreted_with_one_warning(how, why):
    s = load_scenario('reference_arm', {'impact.duration': 0.02, 'linkage.preload': 0.02})
    expected = simulate(s, kernel='numpy').summary.peak_force_n
    # numba's own switch to run "compiled" functions in the interpreter: its intrinsics
    # then fail, as a broken compiler would.
    env = {} if how else {'NUMBA_DISABLE_JIT': '1'}
    done = run_python('import sys\n' + how + FALLBACK, **env)
    assert done.returncode == 0, done.stderr
    warnings = [line for line in done.stderr.splitlines() if line.strip()]
    assert len(warnings) == 1, done.stderr
    assert why in warnings[0] and 'runs interpreted: same results, slower' in warnings[0]
    kind_one, kind_many, force_one, force_many = done.stdout.split()
    assert (kind_one, kind_many) == ('numpy', 'numpy')
    assert float(force_one) == expected
    assert float(force_many) == pytest.approx(expected, rel=1e-8)  # lockstep, see above


CACHE_PROBE = """
import numpy as np
from safe_linkage.core import compiled
double = compiled._cached(KEY)(lambda x: 2.0 * x)
assert double(np.float64(3.0)) == 6.0
print(compiled.CACHE_ROOT, sum(double.stats.cache_hits.values()),
      sum(double.stats.cache_misses.values()))
"""


def test_compiled_code_is_cached_by_the_hash_of_its_sources(tmp_path):
    def run(key):
        done = run_python(CACHE_PROBE.replace('KEY', repr(key)),
                          NUMBA_CACHE_DIR=str(tmp_path))
        assert done.returncode == 0, done.stderr
        root, hits, misses = done.stdout.split()
        return root, int(hits), int(misses)

    root, hits, misses = run('a' * 64)
    assert root == str(tmp_path / 'safe_linkage')
    assert (hits, misses) == (0, 1)  # compiled, and written to the cache
    assert (tmp_path / 'safe_linkage' / ('a' * 32)).is_dir()
    assert run('a' * 64)[1:] == (1, 0)  # a fresh process loads it
    assert run('b' * 64)[1:] == (0, 1)  # other sources: compiled anew, in their own folder
    folders = {p.name for p in (tmp_path / 'safe_linkage').iterdir()}
    assert {'a' * 32, 'b' * 32} <= folders
