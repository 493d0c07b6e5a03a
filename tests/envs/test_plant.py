"""The plant as an API (flutter_env.plant): equal to what the environment steps."""

import control
import gymnasium as gym
import numpy as np
import pytest

import flutter_env
from flutter_env._validate import FlutterInputError


def _replay(gust: str, actuator: str = "limited", **kw):
    """Max relative residual of the env's transition against the sampled plant (the noise
    input's part removed by least squares), over 100 steps (0.2 s) of a smooth command."""
    env = gym.make("FlutterSuppression-v0", gust=gust, actuator=actuator, **kw)
    P = flutter_env.plant(dt=0.002, gust=gust, actuator=actuator, **kw)
    o, _ = env.reset(seed=3)
    core = env.unwrapped.core
    nz = P.nstates - 2
    x = np.r_[core.z[0], core.delta[0], core.delta[0]]
    err = 0.0
    for k in range(100):
        a = np.float32(0.3 * np.sin(0.05 * k))
        o, _, term, _, info = env.step(np.array([a]))
        assert not term
        new = np.r_[core.z[0], info["delta"], x[nz]]
        res = new - (P.A @ x + P.B[:, 0] * float(a) * core.command_scale)
        if P.ninputs > 1:
            xi, *_ = np.linalg.lstsq(P.B[:, 1:], res, rcond=None)
            res = res - P.B[:, 1:] @ xi
        err = max(err, float(np.abs(res).max() / np.abs(new).max()))
        y = P.C @ new
        np.testing.assert_allclose(y[:o.size], o, rtol=2e-6, atol=1e-6 * float(np.abs(o).max()))
        names = P.output_labels
        for key in ("delta", "delta_rate", "tip_deflection", "w_g"):
            assert y[names.index(key)] == pytest.approx(info[key], rel=1e-9, abs=1e-12)
        x = new
    return err


@pytest.mark.parametrize("gust, actuator, kw", [("none", "limited", {}), ("von_karman", "limited", {}),
                                                 ("von_karman", "ideal", {}),
                                                 ("dryden", "limited", {"actuator_lag": 0.01, "observation": "full"})])
def test_sampled_plant_is_the_environments_transition(gust, actuator, kw):
    # Reference: the environment's own step (a second method inside the project), to 1e-12 relative
    assert _replay(gust, actuator, **kw) < 1e-12


def test_continuous_plant_samples_to_the_environments_poles():
    # Reference: z = exp(s dt) maps the continuous plant's eigenvalues onto the sampled one's
    Pc = flutter_env.plant()
    Pd = flutter_env.plant(dt=0.002)
    nz = Pc.nstates
    zd = np.sort_complex(np.linalg.eigvals(Pd.A[:nz, :nz]))
    zc = np.sort_complex(np.exp(np.linalg.eigvals(Pc.A) * 0.002))
    np.testing.assert_allclose(zd, zc, rtol=1e-9, atol=1e-12)
    assert Pc.input_labels == ["delta", "gust_noise"]
    assert isinstance(Pd, control.StateSpace) and Pd.dt == 0.002
    # above flutter: an unstable pair
    assert np.linalg.eigvals(Pc.A).real.max() > 0


def test_plant_names_and_bad_input():
    P = flutter_env.plant(dt=0.002, observation="sensors")
    assert P.output_labels[:3] == ["obs_accel1", "obs_accel2", "obs_accel3"]
    assert P.state_labels[0] == "q1" and P.state_labels[-2:] == ["delta", "delta_prev"]
    with pytest.raises(FlutterInputError, match="qbar_ratio must be one number"):
        flutter_env.plant(qbar_ratio={"uniform": [1.0, 2.0]})
    with pytest.raises(TypeError, match="unknown environment argument"):
        flutter_env.plant(frameskip=4)


@pytest.mark.parametrize("task", ["FlutterSuppression-v0", "FlutterGoland-v0"])
def test_unknown_argument_in_pythons_wording(task):
    """Reference: Python's own TypeError for an unexpected keyword argument. torchrl's GymEnv
    passes ``frameskip`` and drops it only when the TypeError says "unexpected keyword argument
    'frameskip'"; this is that client's check."""
    import gymnasium as gym

    import flutter_env  # noqa: F401  (registers the tasks)
    with pytest.raises(TypeError) as err:
        gym.make(task, frameskip=4)
    assert "got an unexpected keyword argument 'frameskip'" in str(err.value)
    assert "valid: " in str(err.value) and "\n" not in str(err.value)
