"""``flutter-bench``: the project's one command line.

    flutter-bench modes --wing newsom --json
    flutter-bench flutter --wing newsom --mach 0.9 --method rfa --json
    flutter-bench describe --wing newsom --out DIR
"""

from __future__ import annotations

import argparse
import json
import math
import sys
from typing import Sequence

import numpy as np

from flutter_env._validate import FlutterInputError, check_mach, check_positive


def _parse_sets(items: Sequence[str] | None) -> dict:
    out = {}
    for item in items or []:
        if "=" not in item or not item.split("=", 1)[0].strip():
            raise FlutterInputError(f"--set expects NAME=VALUE, got {item!r}")
        k, v = item.split("=", 1)
        out[k.strip()] = v.strip()
    return out


def _wing(args):
    from flutter_env.wings import get_wing

    return get_wing(args.wing, **_parse_sets(getattr(args, "set", None)))


def _jsonable(obj):
    if isinstance(obj, dict):
        return {k: _jsonable(v) for k, v in obj.items()}
    if isinstance(obj, (list, tuple)):
        return [_jsonable(v) for v in obj]
    if isinstance(obj, (np.floating, np.integer)):
        return obj.item()
    if isinstance(obj, np.ndarray):
        return _jsonable(obj.tolist())
    if isinstance(obj, float) and not math.isfinite(obj):
        return None
    return obj


def _print(obj: dict, as_json: bool) -> None:
    if as_json:
        print(json.dumps(_jsonable(obj), indent=2))
        return
    width = max(len(k) for k in obj)
    for k, v in obj.items():
        if isinstance(v, float):
            v = f"{v:.6g}"
        elif isinstance(v, (list, tuple)) and v and isinstance(v[0], float):
            v = ", ".join(f"{x:.4g}" for x in v)
        print(f"{k:<{width}}  {v}")


def cmd_modes(args) -> int:
    wing = _wing(args)
    st = wing.structure()
    freqs = st.natural_frequencies / (2 * math.pi)
    _print({"wing": wing.name, "frequencies_hz": [float(f) for f in freqs], "labels": list(st.labels)}, args.json)
    return 0


def flutter_summary(wing, mach: float | None, aero: str | None, method: str, sweep: str | None,
                    density: float | None, velocity: float | None) -> dict:
    """The flutter point of a wing as a plain dict (the ``flutter`` command's JSON)."""
    from flutter_env.flutter import flutter_pk, flutter_rfa

    mach = wing.machs[-1] if mach is None else check_mach(mach)
    aero = wing.check_aero(aero)
    st = wing.structure()
    tb = wing.tables(mach, aero)
    sw = wing.sweep_at(mach)
    if sweep == "density" or velocity is not None:
        sw = {"velocity": check_positive("velocity", velocity if velocity is not None else
                                         sw.get("velocity") or mach * getattr(wing, "speed_of_sound", 340.0),
                                         "m/s")}
    elif sweep == "velocity" or density is not None:
        sw = {"density": check_positive("density", density if density is not None else
                                        sw.get("density") or 1.225, "kg/m^3")}
    if method == "pk":
        fp = flutter_pk(st, tb, **sw)
        fit = None
    elif method == "rfa":
        fit = wing.fit(st, tb, sw)  # the wing's own fit (lags, weights), as its card uses
        fp = flutter_rfa(st, fit, **sw)
    else:
        raise FlutterInputError(f"--method must be 'rfa' or 'pk', got {method!r}")
    out = {"wing": wing.name, "mach": mach, "aero": aero, "method": method, "sweep": fp.sweep,
           "qbar_pa": fp.qbar, "omega_rad_s": fp.omega, "frequency_hz": fp.omega / (2 * math.pi),
           "k_reduced": fp.k_reduced, "velocity_m_s": fp.velocity, "density_kg_m3": fp.density}
    if fit is not None:
        out["lag_roots"] = [float(b) for b in fit.betas]
    if wing.name == "typical-section":
        out["speed_index"] = fp.velocity / (wing.semichord * wing.omega_alpha)
        out["frequency_ratio"] = fp.omega / wing.omega_alpha
    return out


def cmd_flutter(args) -> int:
    wing = _wing(args)
    out = flutter_summary(wing, args.mach, args.aero, args.method, args.sweep, args.density, args.velocity)
    _print(out, args.json)
    return 0


def cmd_describe(args) -> int:
    from flutter_env.report import describe_wing

    wing = _wing(args)
    card = describe_wing(wing, args.out)
    if args.json:
        _print(card, True)
    else:
        print(card["markdown"])
    return 0


def gust_summary(wing, mach: float | None, sigma: float = 1.0, scale: float | None = None,
                 band_factor: float = 1.5, out: str | None = None) -> dict:
    """The von Kármán forming filter at the wing's airspeed (the ``gust`` command's JSON)."""
    from flutter_env.gust import VON_KARMAN_SCALE, GustSpec, filter_variance, max_band_error
    from flutter_env.spectral import default_band

    model = wing.model(mach)
    velocity = model.velocity if model.sweep == "density" else model.flutter().velocity
    band = default_band(model.structure.natural_frequencies, band_factor)
    spec = GustSpec("von_karman", velocity, sigma=check_positive("sigma", sigma, "m/s"),
                    scale=VON_KARMAN_SCALE if scale is None else scale, band=band)
    f = spec.filter()
    unit = GustSpec("von_karman", velocity, 1.0, spec.scale, band).filter()
    num, den = unit.tf()
    result = {"wing": wing.name, "mach": model.mach, "velocity_m_s": velocity, "sigma_m_s": spec.sigma,
              "scale_m": spec.scale, "order": f.order, "band_rad_s": [0.0, band],
              "max_band_error": max_band_error(f, spec),
              "variance_fraction": filter_variance(f) / spec.sigma**2,
              "zeros_rad_s": [float(z) for z in unit.zeros], "poles_rad_s": [float(p) for p in unit.poles],
              "num": [float(c) for c in num], "den": [float(c) for c in den]}
    if out:
        from flutter_env.plots import plot_gust_filter

        path = plot_gust_filter(spec, f, f"{out}/gust_psd_mach{model.mach:g}.png")
        result["plot"] = str(path)
    return result


def cmd_gust(args) -> int:
    wing = _wing(args)
    out = gust_summary(wing, args.mach, args.sigma, args.scale, args.band_factor, args.out)
    _print(out, args.json)
    return 0


def cmd_paper(args) -> int:
    from benchmarks.paper import build_report

    wing = _wing(args)
    data = build_report(wing, args.out, progress=not args.no_progress)
    if args.json:
        _print({k: v for k, v in data.items() if k != "markdown"}, True)
    else:
        print(data["markdown"])
    return 0


def linear_controller(name: str, model, qbar_ratio: float):
    """A named linear law designed at ``qbar_ratio`` × q̄_F (its gains K)."""
    from agents.lqr import LAW_NAMES, design_law

    if name not in LAW_NAMES or name == "lqr":
        valid = [n for n in LAW_NAMES if n != "lqr"]
        raise FlutterInputError(f"unknown controller {name!r}; valid: {', '.join(valid)}")
    return design_law(name, model, qbar_ratio)


def _env_kwargs(items: Sequence[str] | None) -> dict:
    """``--env-kwarg NAME=VALUE``: numbers, 'a,b' ranges as tuples, anything else as text."""
    out = {}
    for item in items or []:
        if "=" not in item:
            raise FlutterInputError(f"--env-kwarg needs NAME=VALUE, got {item!r}")
        k, v = item.split("=", 1)
        parts = v.split(",")
        try:
            vals = [float(p) for p in parts]
            out[k] = vals[0] if len(vals) == 1 else tuple(vals)
        except ValueError:
            out[k] = v
    return out


def cmd_evaluate(args) -> int:
    from benchmarks.metrics import OBSERVATION_OF, linear_metrics, run_episodes

    wing = _wing(args)
    model = wing.model(args.mach)
    ratio = check_positive("qbar-ratio", args.qbar_ratio)
    law = linear_controller(args.controller, model, 1.5)  # gains fixed at the design point
    out = {"controller": args.controller, **linear_metrics(model, law.gains, ratio * model.flutter().qbar)}
    out["law_design_qbar_pa"] = law.qbar
    if args.episodes > 0:
        kw = {"wing": wing, "mach": model.mach, "qbar_ratio": ratio, "actuator": args.actuator,
              "gust_intensity": args.gust_intensity, "observation": OBSERVATION_OF[args.controller],
              **_env_kwargs(args.env_kwarg)}
        td = run_episodes(lambda venv: law.bind(venv.observation_layout(), venv.position_limit), kw,
                          args.episodes, args.duration, args.seed)
        out.update(td)
    _print(out, args.json)
    return 0


def build_parser() -> argparse.ArgumentParser:
    p = argparse.ArgumentParser(prog="flutter-bench", description=__doc__,
                                formatter_class=argparse.RawDescriptionHelpFormatter)
    sub = p.add_subparsers(dest="command", required=True)

    def wing_args(sp):
        sp.add_argument("--wing", default="newsom", help="newsom (default), goland, typical-section")
        sp.add_argument("--set", action="append", metavar="NAME=VALUE", help="override a wing parameter")
        sp.add_argument("--json", action="store_true", help="machine-readable output")

    sp = sub.add_parser("modes", help="natural frequencies of a wing")
    wing_args(sp)
    sp.set_defaults(func=cmd_modes)

    sp = sub.add_parser("flutter", help="open-loop flutter point")
    wing_args(sp)
    sp.add_argument("--mach", type=float, default=None)
    sp.add_argument("--aero", default=None, help="dlm | strip (| theodorsen for the typical section)")
    sp.add_argument("--method", default="rfa", help="rfa (root locus of the rational fit) | pk")
    sp.add_argument("--sweep", default=None, choices=["density", "velocity"])
    sp.add_argument("--density", type=float, default=None, help="fixed density for a velocity sweep (kg/m^3)")
    sp.add_argument("--velocity", type=float, default=None, help="fixed airspeed for a density sweep (m/s)")
    sp.set_defaults(func=cmd_flutter)

    sp = sub.add_parser("describe", help="the wing's card and pictures (planform, modes, root locus)")
    wing_args(sp)
    sp.add_argument("--out", default=None, help="folder for card.md and PNG figures")
    sp.set_defaults(func=cmd_describe)

    sp = sub.add_parser("gust", help="von Kármán forming filter at the wing's airspeed, against the exact PSD")
    wing_args(sp)
    sp.add_argument("--mach", type=float, default=None)
    sp.add_argument("--sigma", type=float, default=1.0, help="rms gust velocity (m/s)")
    sp.add_argument("--scale", type=float, default=None, help="scale length L (m), default 762")
    sp.add_argument("--band-factor", type=float, default=1.5, help="band top as a multiple of the highest mode")
    sp.add_argument("--out", default=None, help="folder for the PSD comparison plot")
    sp.set_defaults(func=cmd_gust)

    sp = sub.add_parser("paper", help="the paper's study redone on the wing: report.md, report.json, figures")
    wing_args(sp)
    sp.add_argument("--out", default="out/paper", help="folder for the report (default out/paper)")
    sp.add_argument("--no-progress", action="store_true", help="no progress bar")
    sp.set_defaults(func=cmd_paper)

    sp = sub.add_parser("evaluate", help="metrics of a control law at a condition")
    wing_args(sp)
    sp.add_argument("--controller", default="lqr-partial", help="open-loop | lqr-full | lqr-partial | lqr-weighted")
    sp.add_argument("--mach", type=float, default=0.9)
    sp.add_argument("--qbar-ratio", type=float, default=1.5, help="dynamic pressure / open-loop flutter q̄")
    sp.add_argument("--episodes", type=int, default=10, help="time-domain episodes (0: frequency domain only)")
    sp.add_argument("--duration", type=float, default=10.0, help="episode length (s)")
    sp.add_argument("--seed", type=int, default=0, help="episode i uses seed + i")
    sp.add_argument("--actuator", default="limited", help="limited (default) | ideal")
    sp.add_argument("--gust-intensity", type=float, default=1.0, help="rms gust velocity (m/s)")
    sp.add_argument("--env-kwarg", action="append", metavar="NAME=VALUE", help="any environment argument")
    sp.set_defaults(func=cmd_evaluate)
    return p


def main(argv: Sequence[str] | None = None) -> int:
    parser = build_parser()
    args = parser.parse_args(argv)
    try:
        return int(args.func(args) or 0)
    except FlutterInputError as exc:
        print(f"flutter-bench: error: {exc}", file=sys.stderr)
        return 2


if __name__ == "__main__":
    sys.exit(main())
