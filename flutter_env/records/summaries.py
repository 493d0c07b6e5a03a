"""Plain-dict summaries of two analyses, as the ``flutter`` and ``gust`` commands print them."""

from __future__ import annotations

import math

from flutter_env._validate import FlutterInputError, check_mach, check_positive
from flutter_env.aeroelastic.atmosphere import SEA_LEVEL_DENSITY, SEA_LEVEL_SPEED_OF_SOUND
from flutter_env.aeroelastic.flutter import flutter_pk, flutter_rfa
from flutter_env.analysis.gust import VON_KARMAN_SCALE, GustSpec, filter_variance, max_band_error
from flutter_env.analysis.spectral import default_band
from flutter_env.records.plots import plot_gust_filter


def flutter_summary(wing, mach: float | None = None, aero: str | None = None, method: str = "rfa",
                    sweep: str | None = None, density: float | None = None, velocity: float | None = None) -> dict:
    """The open-loop flutter point of a wing: root locus of its own Roger fit (``rfa``, the
    weights and lags its card uses) or the p-k method (``pk``), swept in density at fixed
    airspeed or in airspeed at fixed density (defaults: the wing's own sweep; the other's
    fixed value from the wing, else sea level)."""

    mach = wing.machs[-1] if mach is None else check_mach(mach)
    aero = wing.check_aero(aero)
    st = wing.structure()
    tb = wing.tables(mach, aero)
    sw = wing.sweep_at(mach)
    if sweep == "density" or velocity is not None:
        u = velocity if velocity is not None else (
            sw.get("velocity") or mach * getattr(wing, "speed_of_sound", SEA_LEVEL_SPEED_OF_SOUND))
        sw = {"velocity": check_positive("velocity", u, "m/s")}
    elif sweep == "velocity" or density is not None:
        rho = density if density is not None else (sw.get("density") or SEA_LEVEL_DENSITY)
        sw = {"density": check_positive("density", rho, "kg/m^3")}
    if method == "pk":
        fp = flutter_pk(st, tb, **sw)
        fit = None
    elif method == "rfa":
        fit = wing.fit(st, tb, sw)
        fp = flutter_rfa(st, fit, **sw)
    else:
        raise FlutterInputError(f"method must be 'rfa' or 'pk', got {method!r}")
    out = {"wing": wing.name, "mach": mach, "aero": aero, "method": method, "sweep": fp.sweep,
           "qbar_pa": fp.qbar, "omega_rad_s": fp.omega, "frequency_hz": fp.omega / (2 * math.pi),
           "k_reduced": fp.k_reduced, "velocity_m_s": fp.velocity, "density_kg_m3": fp.density}
    if fit is not None:
        out["lag_roots"] = [float(b) for b in fit.betas]
    out.update(wing.flutter_indices(fp))
    return out


def gust_summary(wing, mach: float | None, gust_intensity: float = 1.0, scale: float | None = None,
                 band_factor: float = 1.5, out: str | None = None) -> dict:
    """The von Kármán forming filter at the wing's airspeed (at its flutter point where the
    wing sweeps airspeed): order, band error, variance fraction, zeros, poles and the unit
    filter's transfer function; with ``out``, its PSD against the exact one as a PNG."""

    model = wing.model(mach)
    velocity = model.velocity if model.sweep == "density" else model.flutter().velocity
    band = default_band(model.structure.natural_frequencies, band_factor)
    spec = GustSpec("von_karman", velocity, gust_intensity=check_positive("gust_intensity", gust_intensity, "m/s"),
                    scale=VON_KARMAN_SCALE if scale is None else scale, band=band)
    f = spec.filter()
    unit = GustSpec("von_karman", velocity, 1.0, spec.scale, band).filter()
    num, den = unit.tf()
    result = {"wing": wing.name, "mach": model.mach, "velocity_m_s": velocity,
              "gust_intensity_m_s": spec.gust_intensity, "scale_m": spec.scale, "order": f.order,
              "band_rad_s": [0.0, band],
              "max_band_error": max_band_error(f, spec),
              "variance_fraction": filter_variance(f) / spec.gust_intensity**2,
              "zeros_rad_s": [float(z) for z in unit.zeros], "poles_rad_s": [float(p) for p in unit.poles],
              "num": [float(c) for c in num], "den": [float(c) for c in den]}
    if out:
        path = plot_gust_filter(spec, f, f"{out}/gust_psd_mach{model.mach:g}.png")
        result["plot"] = str(path)
    return result
