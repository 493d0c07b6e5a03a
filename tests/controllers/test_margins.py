"""Loop margins of the sampled loop and the robust flutter boundary (agents.margins).

References: analytic discrete loops — a first-order lag L = k (1 - a)/(z - a) (gain margin
(1 + a)/((1 - a) k) at the Nyquist frequency, the phase crossover in closed form, the disk
margin from the two real-axis points of its circular Nyquist plot), the same loop behind n
steps of delay (the phase margin falls by ω_c n dt, stability is lost past the delay margin);
python-control's continuous margins of k/(s + 1)³ against the zero-order-hold sampled loop as
dt → 0; and on the wing, the eigenvalues of A_0 + k e^{iφ} b c just inside and outside every
margin.
"""

import math

import numpy as np
import pytest

from agents.margins import BrokenLoop, command_loop, law_margins, margins, robust_boundary
from flutter_env.analysis.discrete import zoh


def _lag(a: float, k: float, dt: float = 0.01, delay: int = 0) -> BrokenLoop:
    """L = k (1 - a) z^-delay / (z - a) as (A_0, b, c): the lag's state x' = a x + u, then a
    delay line d_1' = x, d_(i+1)' = d_i, the loop's signal -k (1 - a) times the last state."""
    n = 1 + delay
    A = np.zeros((n, n))
    A[0, 0] = a
    for i in range(1, n):
        A[i, i - 1] = 1.0
    b = np.zeros(n)
    b[0] = 1.0
    c = np.zeros(n)
    c[-1] = -k * (1 - a)
    return BrokenLoop(A, b, c, dt)


def test_first_order_lag_gain_and_phase_margins_are_exact():
    a, k, dt = 0.6, 2.0, 0.01
    m = margins(_lag(a, k, dt))
    assert m.stable and m.unstable_open_loop_poles == 0
    assert m.gain_margin_up_db == pytest.approx(20 * math.log10((1 + a) / ((1 - a) * k)), abs=1e-9)
    assert m.gain_margin_down_db is None  # the closed loop stays stable for every smaller gain
    theta = math.acos((1 + a * a - (k * (1 - a)) ** 2) / (2 * a))  # |e^{iθ} - a| = k (1 - a)
    pm = 180.0 - math.degrees(np.angle(np.exp(1j * theta) - a))
    assert m.phase_margin_deg == pytest.approx(pm, abs=1e-7)
    assert m.gain_crossover_rad_s[0] == pytest.approx(theta / dt, rel=1e-9)
    assert m.delay_margin_ms == pytest.approx(1e3 * math.radians(pm) / (theta / dt), rel=1e-7)


def test_disk_margin_of_a_circular_nyquist_plot():
    a, k = 0.6, 2.0
    m = margins(_lag(a, k))
    # the Nyquist plot is a circle centred on the real axis through L(1) = k and L(-1) = -k (1 - a)/(1 + a):
    # |S - 1/2| = |1 - L| / (2 |1 + L|) peaks at one of those two points
    peak = max(abs(1 - L) / (2 * abs(1 + L)) for L in (k, -k * (1 - a) / (1 + a)))
    assert m.disk_alpha == pytest.approx(1 / peak, rel=1e-6)
    assert m.disk_phase_margin_deg == pytest.approx(math.degrees(2 * math.atan(m.disk_alpha / 2)), rel=1e-12)
    control = pytest.importorskip("control")
    dm, _, _ = control.disk_margins(_lag(a, k).to_control(), np.geomspace(1e-2, math.pi / 0.01 * 0.999, 4000))
    assert m.disk_alpha == pytest.approx(float(np.min(dm)), rel=1e-3)


def test_delay_lowers_the_phase_margin_by_omega_c_n_dt_and_destabilises_past_the_delay_margin():
    a, k, dt = 0.95, 1.5, 0.01
    base = margins(_lag(a, k, dt))
    wc = base.gain_crossover_rad_s[0]
    for n in (1, 2):
        m = margins(_lag(a, k, dt, delay=n))
        assert m.phase_margin_deg == pytest.approx(base.phase_margin_deg - math.degrees(wc * n * dt), abs=1e-6)
    n_max = base.delay_margin_ms * 1e-3 / dt
    assert _lag(a, k, dt, delay=int(math.floor(n_max))).closed_loop_stable()
    assert not _lag(a, k, dt, delay=int(math.ceil(n_max))).closed_loop_stable()


def test_sampled_margins_tend_to_python_controls_continuous_ones():
    control = pytest.importorskip("control")
    k = 2.0
    G = control.tf([k], [1, 3, 3, 1])  # k / (s + 1)³: GM = 8 / k, phase crossover at √3 rad/s
    gm, pm, _, _, wc, _ = control.stability_margins(G)
    ss = control.tf2ss(G)
    for dt, tol_db, tol_deg in ((1e-3, 0.02, 0.1), (1e-4, 0.002, 0.01)):
        Phi, Gam = zoh(np.asarray(ss.A), np.asarray(ss.B), dt)
        m = margins(BrokenLoop(Phi, Gam[:, 0], -np.asarray(ss.C)[0], dt), n_grid=2000)
        assert m.gain_margin_up_db == pytest.approx(20 * math.log10(gm), abs=tol_db)
        assert m.phase_margin_deg == pytest.approx(pm, abs=tol_deg)
    assert 20 * math.log10(gm) == pytest.approx(20 * math.log10(8 / k), abs=1e-6)


@pytest.fixture(scope="module")
def wing_loop(newsom_models):
    from agents.certificate import linearize
    from agents.controllers.linear import design_law
    from flutter_env.envs.sb3 import FlutterVecEnv

    venv = FlutterVecEnv(1, seed=0, observation="partial")
    venv.reset()
    law = design_law("lqr-partial", newsom_models[0.9], 1.5).for_env(venv)
    return venv.core, law, command_loop(venv.core, venv.core.cond[0], linearize(law, venv.core.obs_dim))


def test_wing_margins_are_where_the_eigenvalues_cross(wing_loop):
    core, law, loop = wing_loop
    m = margins(loop)
    assert m.stable and m.unstable_open_loop_poles == 2  # the flutter pair at 1.5 q̄_F
    for db in (m.gain_margin_up_db, m.gain_margin_down_db):
        k = 10 ** (db / 20)
        inside, outside = (k * 0.999, k * 1.001) if k > 1 else (k * 1.001, k * 0.999)
        assert loop.closed_loop_stable(inside) and not loop.closed_loop_stable(outside)
    ph = math.radians(m.phase_margin_deg)
    assert loop.closed_loop_stable(1.0, 0.99 * ph) and loop.closed_loop_stable(1.0, -0.99 * ph)
    assert not (loop.closed_loop_stable(1.0, 1.01 * ph) and loop.closed_loop_stable(1.0, -1.01 * ph))
    # the broken loop closes back into the certificate's loop
    from agents.certificate import closed_loop, linearize

    np.testing.assert_allclose(loop.A0 + np.outer(loop.b, loop.c),
                               closed_loop(core, core.cond[0], linearize(law, core.obs_dim)), atol=1e-12)


def test_unstable_loop_and_unlinearisable_law_say_so(wing_loop):
    core, law, _ = wing_loop
    from agents.controllers.interface import Controller

    class Opaque(Controller):
        observation = "partial"

        def linearize(self, obs_dim):
            raise NotImplementedError("a lookup table")

    assert law_margins(Opaque(), core)["note"].startswith("no margins: not linearisable")

    class Zero(Controller):
        observation = "partial"

        def predict(self, observation, state=None, episode_start=None, deterministic=True):
            return np.zeros((np.atleast_2d(observation).shape[0], 1), np.float32), state

    m = law_margins(Zero(), core)["command"]
    assert not m["stable"] and m["unstable_open_loop_poles"] == 2 and "unstable" in m["note"]


def test_robust_boundary_lies_below_the_small_signal_one(wing_loop):
    from agents.certificate import linearized_boundary

    core, law, _ = wing_loop
    rb = robust_boundary(law, core, 0.9, lo=0.5, hi=3.0)
    small = linearized_boundary(law, core, 0.9, hi=3.0)["qbar_ratio"]
    assert rb["robust_disk_boundary_ratio"] is not None and rb["robust_disk_boundary_ratio"] < small
    assert rb["robust_mil_boundary_ratio"] is None or rb["robust_mil_boundary_ratio"] <= small


def test_loop_perturbation_arguments_recover_the_linearised_margins(newsom_models):
    # Reference: the margins of the linearised loop (ideal actuator, no gust: the environment is
    # that linear loop until the ±90 deg stops): a gain or a delay just inside a margin decays, just
    # outside grows; loop_gain / loop_delay act between the law's command and the actuator
    import math

    from gymnasium.utils import seeding

    from agents.certificate import linearize
    from agents.controllers.linear import design_law
    from flutter_env.envs.core import FlutterCore

    kw = dict(mach=0.9, qbar_ratio=1.5, observation="partial", actuator="ideal", gust="none")
    one = FlutterCore(1, **kw)
    one.reset_one(0, seeding.np_random(0)[0])
    law = design_law("lqr-partial", newsom_models[0.9], 1.5).for_env(one)
    m = margins(command_loop(one, one.cond[0], linearize(law, one.obs_dim)))
    ku, kd = 10 ** (m.gain_margin_up_db / 20), 10 ** (m.gain_margin_down_db / 20)
    nd = m.delay_margin_ms * 1e-3 / one.dt
    gains = [ku * 0.9, kd * 1.1, 1.0, ku * 1.1, kd * 0.9, 1.0]
    delays = [0, 0, int(math.floor(nd)), 0, 0, int(math.ceil(nd))]
    stable = [True, True, True, False, False, False]
    core = FlutterCore(len(gains), per_copy_loops=True, **kw)
    for i in range(core.n):
        core.reset_one(i, seeding.np_random(0)[0])
    core.set_loops(np.array(gains), np.array(delays))
    obs, first, last, tip0, tip1 = core.observe(), *np.zeros((4, core.n))
    for k in range(4000):
        a, _ = law.predict(obs)
        tip = np.abs(core.step(a[:, 0])["tip"])
        obs = core.observe()
        if k < 500:
            first, tip0 = np.maximum(first, np.abs(core.delta)), np.maximum(tip0, tip)
        elif k >= 3500:
            last, tip1 = np.maximum(last, np.abs(core.delta)), np.maximum(tip1, np.nan_to_num(tip, nan=np.inf))
    stop = 0.99 * core.position_limit  # an unstable loop grows onto the ±90 deg stops, or the wing flutters
    for i, ok in enumerate(stable):
        grew = last[i] >= stop or tip1[i] > 10 * tip0[i]
        assert (last[i] < 1e-2 * first[i]) if ok else grew, (gains[i], delays[i], first[i], last[i])


def test_loop_perturbation_arguments_are_checked():
    from flutter_env._validate import FlutterInputError
    from flutter_env.config import EnvConfig
    from flutter_env.evaluation.episodes import Cell

    for kw, match in (({"loop_gain": 0.0}, "loop_gain"), ({"loop_delay": 2.5}, "loop_delay"),
                      ({"loop_delay": 101}, "loop_delay")):
        with pytest.raises(FlutterInputError, match=match):
            EnvConfig.from_kwargs(**kw)
        with pytest.raises(FlutterInputError, match=match):
            Cell(1.5, **kw)


def test_output_disk_margin_of_one_accelerometer_is_its_loop_at_a_time_margin(newsom_models):
    # Reference: with a single measured output the multi-loop output disk margin is the single loop's
    from agents.controllers.observer import design_lqg
    from flutter_env.envs.sb3 import FlutterVecEnv

    venv = FlutterVecEnv(1, seed=0, observation="sensors", sensors=((0.4, 0.9),))
    venv.reset()
    m = law_margins(design_lqg(newsom_models[0.9], 1.5).for_env(venv), venv.core)
    assert len(m["sensors"]) == 1 and m["sensors"][0]["stable"]
    assert m["output_disk_alpha"] == pytest.approx(m["sensors"][0]["disk_alpha"], rel=2e-3)


def test_robust_boundary_is_read_from_the_design_point_up(wing_loop):
    # Reference: the loop margins at the design point themselves (margins of command_loop):
    # the boundary is None exactly where they miss the requirement there, and the status names
    # what they miss; from a design point where they hold, the boundary is the last ratio up to
    # which they hold (at or above that design point)
    from agents.certificate import linearize
    from agents.margins import margin_curve, shortfall

    core, law, _ = wing_loop
    ratios = np.round(np.arange(1.0, 3.0, 0.05), 6)
    for design in (1.0, 1.5):
        c = margin_curve(law, core, 0.9, ratios, design_ratio=design)
        at = margins(command_loop(core, core.condition(0.9, design), linearize(law, core.obs_dim)))
        if at.meets_mil_spec:
            assert c["robust_mil_boundary_ratio"] >= design and c["robust_mil_status"].startswith("met up to")
        else:
            assert c["robust_mil_boundary_ratio"] is None
            assert c["robust_mil_status"] == f"not met at the design point: {shortfall(at)}" and shortfall(at)
