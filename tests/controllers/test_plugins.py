"""Controllers as plug-ins: the registry's names and errors, a linear law's linearisation and the
loop matrix with controller states against simulation."""


import numpy as np
import pytest
from gymnasium.utils import seeding

from agents.certificate import certify, closed_loop, linearize
from agents.controllers.interface import Controller, LinearizedController
from agents.controllers.linear import design_law
from agents.controllers.registry import check_controller, entry, make_controller, names
from flutter_env._validate import FlutterInputError
from flutter_env.envs.core import FlutterCore
from flutter_env.wings import NEWSOM

# -- controllers ---------------------------------------------------------------------------------

def test_registry_names_and_errors():
    assert {"open-loop", "lqr-full", "lqr-partial", "lqr-weighted", "ppo-partial", "ppo-full"} <= set(names())
    assert entry("ppo:/some/run").kind == "learned" and entry("lqr-full").kind == "linear"
    with pytest.raises(FlutterInputError, match="unknown controller 'mpc-x'.*ppo:PATH"):
        check_controller("mpc-x")
    law = make_controller("lqr-partial", NEWSOM, 0.9)
    assert law.observation == "partial" and make_controller("lqr-full", NEWSOM, 0.9).observation == "full"


def test_linear_law_linearization_is_exact():
    # Reference: central differences of the law's own predict (the base class's default)
    core = FlutterCore(1, actuator="ideal", observation="partial")
    core.reset_one(0, seeding.np_random(0)[0])
    bound = design_law("lqr-partial", core.model(0.9)).for_env(core)
    exact = bound.linearize(core.obs_dim).D[0]
    fd = Controller.linearize(bound, core.obs_dim).D[0]
    np.testing.assert_allclose(exact, fd, rtol=1e-5, atol=1e-9 * np.abs(exact).max())


class _FilteredLaw(Controller):
    """a = D o + c x_c, x_c' = α x_c + b·o: a linear law with one state of memory."""

    name, observation = "filtered", "partial"

    def __init__(self, D, b, alpha, c):
        self.D, self.b, self.alpha, self.c = D, b, alpha, c

    def predict(self, observation, state=None, episode_start=None, deterministic=True):
        o = np.asarray(observation, dtype=float)
        x = np.zeros(1) if state is None else state
        a = np.array([self.D @ o + self.c * x[0]], dtype=np.float32)
        return a, np.array([self.alpha * x[0] + self.b @ o])

    def linearize(self, obs_dim):
        return LinearizedController(np.array([[self.alpha]]), self.b[None, :], np.array([[self.c]]), self.D[None, :])


@pytest.mark.parametrize("actuator, lag", [("ideal", 0.0), ("limited", 0.0), ("limited", 0.01)])
def test_loop_matrix_with_controller_states_matches_simulation(actuator, lag):
    # Reference: the environment stepped with the controller (no gust, no limit active); the
    # certificate's loop matrix on [X, δ, δ_prev, x_c] must propagate the same states
    kw = dict(actuator=actuator, actuator_lag=lag, gust="none", observation="partial", limits=(12.0, 1e5),
              initial_tip=0.002)
    core = FlutterCore(1, **kw)
    core.reset_one(0, seeding.np_random(5)[0])
    law = design_law("lqr-partial", core.model(0.9)).for_env(core)
    D = law.linearize(core.obs_dim).D[0]
    rng = np.random.default_rng(2)
    ctrl = _FilteredLaw(D, 0.5 * D * rng.uniform(0.5, 1.5, core.obs_dim), 0.9, 0.2)
    M = closed_loop(core, core.cond[0], linearize(ctrl, core.obs_dim))
    N = core.n_plant
    s = np.concatenate([core.z[0, :N], [0.0, 0.0, 0.0]])
    state = None
    for _ in range(150):
        a, state = ctrl.predict(core.observe1(), state)
        core.step1(float(a[0]))
        s = M @ s
    np.testing.assert_allclose(core.z[0, :N], s[:N], rtol=1e-4, atol=1e-6 * np.abs(s[:N]).max())
    assert core.delta[0] == pytest.approx(s[N], rel=1e-4, abs=1e-9)
    assert certify(ctrl, core).eigenvalues.size == N + 3
