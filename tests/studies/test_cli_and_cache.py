"""The command line (machine-readable output, clear errors) and the disk cache."""

import json

import numpy as np
import pytest

from benchmarks.cli import main
from flutter_env.records.cache import cached_array, key_of


def _run(capsys, *argv):
    rc = main(list(argv))
    out = capsys.readouterr()
    return rc, out.out, out.err


def test_modes_json(capsys):
    rc, out, _ = _run(capsys, "modes", "--wing", "goland", "--json")
    assert rc == 0
    d = json.loads(out)
    assert d["wing"] == "goland"
    assert d["frequencies_hz"][0] == pytest.approx(48.15 / (2 * np.pi), rel=0.01)


def test_flutter_json_typical_section(capsys):
    rc, out, _ = _run(capsys, "flutter", "--wing", "typical-section", "--method", "pk", "--json")
    assert rc == 0
    d = json.loads(out)
    for key in ("wing", "mach", "aero", "method", "qbar_pa", "omega_rad_s", "k_reduced", "velocity_m_s",
                "density_kg_m3", "speed_index", "frequency_ratio"):
        assert key in d
    assert d["speed_index"] == pytest.approx(2.1839, rel=0.005)


def test_flutter_set_override(capsys):
    rc, out, _ = _run(capsys, "flutter", "--wing", "typical-section", "--method", "pk", "--set", "mu=40", "--json")
    assert rc == 0 and json.loads(out)["speed_index"] > 2.3


@pytest.mark.parametrize("argv,needle", [
    (["flutter", "--wing", "newsom", "--mach", "1.2"], "mach must lie in [0, 1)"),
    (["flutter", "--wing", "goland", "--aero", "strip", "--density", "-1"], "density must be > 0"),
    (["flutter", "--wing", "goland", "--aero", "strip", "--sweep", "density", "--velocity", "0"],
     "velocity must be > 0"),
    (["flutter", "--wing", "typical-section", "--set", "mu"], "NAME=VALUE"),
    (["flutter", "--wing", "typical-section", "--set", "nonsense=3"], "unknown parameter 'nonsense'"),
    (["flutter", "--wing", "typical-section", "--set", "mu=-3"], "mu must be > 0"),
    (["modes", "--wing", "concorde"], "unknown wing 'concorde'"),
    (["flutter", "--wing", "goland", "--set", "k_values=0.1,0.2"], "k = 0"),
])
def test_bad_input_clear_error(capsys, argv, needle):
    rc, _, err = _run(capsys, *argv)
    assert rc == 2
    assert needle in err


def test_cache_detects_corrupt_entry(tmp_path, monkeypatch):
    monkeypatch.setenv("FLUTTER_ENV_CACHE", str(tmp_path))
    calls = []

    def compute():
        calls.append(1)
        return np.arange(5.0)

    key = key_of("x", np.ones(3))
    a = cached_array("t", key, compute)
    b = cached_array("t", key, compute)
    assert len(calls) == 1 and np.array_equal(a, b)
    (entry,) = list(tmp_path.glob("t-*.npz"))
    entry.write_bytes(entry.read_bytes()[:40])  # truncate: corrupt
    c = cached_array("t", key, compute)
    assert len(calls) == 2 and np.array_equal(c, a)
    assert key_of("x", np.ones(3)) != key_of("x", np.ones(4))


def test_cache_is_filled_on_one_blas_thread_and_with_the_users_mode(tmp_path, monkeypatch):
    # Reference: threadpoolctl's own report of the pools inside the computation; a cached table
    # must not depend on the thread count of the process that filled the cache
    import os
    import stat

    from threadpoolctl import threadpool_info, threadpool_limits

    monkeypatch.setenv("FLUTTER_ENV_CACHE", str(tmp_path))
    seen = []

    def compute():
        seen.extend(p["num_threads"] for p in threadpool_info() if p["user_api"] == "blas")
        return np.ones(3)

    with threadpool_limits(limits=2):
        cached_array("t", key_of("threads"), compute)
    assert seen and set(seen) == {1}
    (entry,) = list(tmp_path.glob("t-*.npz"))
    umask = os.umask(0)
    os.umask(umask)
    assert stat.S_IMODE(entry.stat().st_mode) == 0o666 & ~umask


def test_describe_writes_card_and_figures(tmp_path, capsys):
    rc, out, _ = _run(capsys, "describe", "--wing", "newsom", "--out", str(tmp_path))
    assert rc == 0
    for name in ("card.md", "card.json", "planform.png", "root_locus_M0.9.png", "root_locus_M0.7.png",
                 "paper_roots.png"):
        assert (tmp_path / name).stat().st_size > 0
    card = json.loads((tmp_path / "card.json").read_text())
    assert card["boxes"] == 118 and card["boxes_on_control_surface"] == 8
    assert card["speed_of_sound_m_s"] == pytest.approx(152.9, abs=0.1)
    md = (tmp_path / "card.md").read_text()
    assert "reconstructed by the project" in md
    # the residual table of every target, the same rows as the calibration's
    rows = card["paper_targets"]
    assert len([r for r in rows if r["tolerance"] is not None]) == 44
    assert f"{sum(bool(r['met']) for r in rows)} of 44 targets met" in md


def test_newsom_flutter_json_keys(capsys):
    rc, out, _ = _run(capsys, "flutter", "--wing", "newsom", "--mach", "0.9", "--json")
    d = json.loads(out)
    assert rc == 0 and d["method"] == "rfa" and d["aero"] == "dlm"
    assert d["velocity_m_s"] == pytest.approx(0.9 * 152.88, rel=1e-3)  # Freon-12, a = 152.9 m/s
    # the command uses the wing's own fit, so it reports the flutter point of the wing's card
    from flutter_env.wings import NEWSOM

    assert d["qbar_pa"] == pytest.approx(NEWSOM.model(0.9).flutter("rfa").qbar, rel=1e-9)


def test_gust_command_json_and_plot(tmp_path, capsys):
    # Reference: the exact von Kármán PSD (MIL-F-8785C); keys as the turbulence issue asks
    assert main(["gust", "--mach", "0.7", "--json", "--out", str(tmp_path)]) == 0
    out = json.loads(capsys.readouterr().out)
    for key in ("order", "velocity_m_s", "band_rad_s", "max_band_error", "variance_fraction", "num", "den"):
        assert key in out
    assert out["velocity_m_s"] == pytest.approx(0.7 * 152.882, rel=1e-4)  # Freon-12
    assert out["max_band_error"] < 0.05 and out["order"] >= 5
    assert 0.99 < out["variance_fraction"] < 1.01
    assert len(out["den"]) == out["order"] + 1 and len(out["num"]) == out["order"]
    assert (tmp_path / "gust_psd_mach0.7.png").stat().st_size > 10_000


def test_evaluate_prints_a_table_of_the_same_fields(capsys):
    # Reference: the --json output of the same command: every field, under its section
    args = ["evaluate", "--episodes", "2", "--duration", "0.5"]
    assert main(args + ["--json"]) == 0
    keys = set(json.loads(capsys.readouterr().out)) - {"episode_data", "engine", "boundaries"}
    assert main(args) == 0
    text = capsys.readouterr().out
    assert "[time domain (engine episodes)]" in text and "[loop margins (linearised, at the command)]" in text
    printed = {line.split()[0] for line in text.splitlines() if line.startswith("  ")}
    assert printed == keys


def test_one_range_syntax():
    # LOW:HIGH is a range everywhere (--env-kwarg, --train-qbar-ratio, --randomise, --curriculum);
    # a,b stays a pair (limits) and, for a drawable argument, the same range
    from benchmarks.cli.args import env_kwargs_arg, range_arg
    from flutter_env.config import EnvConfig, Uniform

    kw = env_kwargs_arg(["qbar_ratio=1.0:2.0", "authority=0.8,1.2", "limits=12,1200"])
    cfg = EnvConfig.from_kwargs(**kw)
    assert cfg.qbar_ratio == Uniform(1.0, 2.0) and cfg.authority == Uniform(0.8, 1.2) and cfg.limits == (12.0, 1200.0)
    assert range_arg("train_qbar_ratio")("1.0:2.0") == range_arg("train_qbar_ratio")("1.0,2.0") == (1.0, 2.0)


@pytest.mark.parametrize("new, old, dest", [
    (["run", "--qbar-ratios", "1,2"], ["run", "--ratios", "1,2"], "qbar_ratios"),
    (["run", "--gust-intensities", "1.5"], ["run", "--gusts", "1.5"], "gust_intensities"),
    (["gust", "--gust-intensity", "2"], ["gust", "--sigma", "2"], "gust_intensity"),
    (["sweep", "--train-qbar-ratio", "1:1.5"], ["sweep", "--train-qbar", "1:1.5"], "train_qbar_ratio"),
])
def test_an_option_named_as_its_quantity_still_reads_its_earlier_name(new, old, dest, capsys):
    # Reference: the option under today's name (one name per quantity; the earlier one hidden)
    from benchmarks.cli.parsers import build_parser

    parser = build_parser()
    assert getattr(parser.parse_args(new), dest) == getattr(parser.parse_args(old), dest)
    with pytest.raises(SystemExit):
        parser.parse_args([new[0], "--help"])
    shown = capsys.readouterr().out
    assert new[1] in shown and old[1] + " " not in shown
