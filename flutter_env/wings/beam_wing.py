"""A cantilever wing on a swept bending–torsion beam, meshed for the doublet lattice.

Spanwise properties follow the local chord: with η = y/s and c(η) the streamwise chord,

    EI(η) = EI_root (c/c_r)^EI_exp,  GJ(η) = GJ_root (c/c_r)^GJ_exp,  m(η) = m_root (c/c_r)^mass_exp
    I_α(η) = m(η) (r_α c⊥)²,   e_cg(η) = (cg_fraction - ea_fraction) c⊥,   c⊥ = c cos Λ_ea

The elastic axis lies at the chord fraction ``ea_fraction`` (its sweep Λ_ea follows from
the planform); cross sections are normal to it (see :mod:`flutter_env.aeroelastic.structure`).
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from functools import cached_property

import numpy as np

from flutter_env._validate import FlutterInputError, check_positive, check_range
from flutter_env.aero.dlm import generalized_forces, panel_aic
from flutter_env.aero.strip import strip_tables
from flutter_env.aero.tables import AeroTables
from flutter_env.aeroelastic.atmosphere import SEA_LEVEL_DENSITY, SEA_LEVEL_SPEED_OF_SOUND
from flutter_env.aeroelastic.geometry import ControlSurface, Mesh, MeshSpec, Planform, build_mesh
from flutter_env.aeroelastic.rfa import parse_rfa
from flutter_env.aeroelastic.statespace import StructuralModel
from flutter_env.aeroelastic.structure import BeamModel, Modes, beam_modes, root_bending_moment
from flutter_env.records.cache import cached_array, key_of
from flutter_env.wings.base import Wing, k_table


@dataclass(frozen=True)
class BeamWing(Wing):
    name: str
    description: str
    semispan: float
    root_chord: float
    tip_chord: float
    le_sweep: float  # rad
    ea_fraction: float
    cg_fraction: float
    EI_root: float
    GJ_root: float
    mass_root: float
    gyration: float  # radius of gyration about the elastic axis, fraction of c⊥
    EI_exp: float = 0.0
    GJ_exp: float = 0.0
    mass_exp: float = 0.0
    hinge_fraction: float = 0.8
    cs_span_start: float = 0.5
    cs_span_end: float = 1.0
    n_span: int = 17
    n_chord: int = 7
    n_chord_surface: int = 1
    n_chord_aft: int = 0  # boxes aft of the hinge off the surface (0: n_chord_surface)
    span_stations: tuple[float, ...] = ()  # strip edges / semispan; empty: n_span equal strips
    n_elements: int = 30
    n_modes: int = 5
    speed_of_sound: float = SEA_LEVEL_SPEED_OF_SOUND
    mach_numbers: tuple[float, ...] = (0.9,)
    k_values: tuple[float, ...] = (0.0, 0.2, 0.4, 0.6, 0.8, 1.0)
    b_ref: float = 0.0  # 0: half the mean geometric chord
    sweep_mode: str = "density"  # 'density': match point U = M a; 'velocity': airspeed at fixed density
    fixed_density: float = SEA_LEVEL_DENSITY
    aero: str = "dlm"
    n_strips: int = 40
    fit_k_scale: float = 0.0  # > 0: Roger fit rows weighted by exp(-k / fit_k_scale)
    paper_targets: bool = False  # the card compares the wing with every published number
    lag_mach: float = 0.0  # > 0: one lag root for every Mach number, β = k_F at this Mach (Wing.fit)
    rfa: str = ""  # '' the wing's own fit (one lag, β = k_F); 'roger-N' N lags (N > 1: optimised roots)

    def __post_init__(self) -> None:
        parse_rfa(self.rfa or None)
        check_range("ea_fraction", self.ea_fraction, 0.0, 1.0, low_open=True, high_open=True)
        check_range("cg_fraction", self.cg_fraction, 0.0, 1.0, low_open=True, high_open=True)
        for name in ("EI_root", "GJ_root", "mass_root", "gyration", "speed_of_sound", "fixed_density"):
            check_positive(name, getattr(self, name))
        if self.gyration <= abs(self.cg_fraction - self.ea_fraction):
            raise FlutterInputError(
                f"gyration must exceed |cg_fraction - ea_fraction| = {abs(self.cg_fraction - self.ea_fraction):.4g}, "
                f"got {self.gyration}")
        if self.sweep_mode not in ("density", "velocity"):
            raise FlutterInputError(f"sweep_mode must be 'density' or 'velocity', got {self.sweep_mode!r}")
        if self.aero not in self.aero_methods:
            raise FlutterInputError(f"aero must be one of {self.aero_methods}, got {self.aero!r}")
        if int(self.n_modes) < 1:
            raise FlutterInputError(f"n_modes must be >= 1, got {self.n_modes}")
        for m in self.mach_numbers:
            check_range("mach", m, 0.0, 1.0, high_open=True)
        k_table(self.k_values)
        if self.lag_mach and self.lag_mach not in self.mach_numbers:
            raise FlutterInputError(f"lag_mach must be 0 or one of mach_numbers {self.mach_numbers}, "
                                    f"got {self.lag_mach}")

    # -- geometry ---------------------------------------------------------------------
    @property
    def machs(self) -> tuple[float, ...]:  # type: ignore[override]
        return tuple(self.mach_numbers)

    @property
    def default_aero(self) -> str:  # type: ignore[override]
        return self.aero

    @cached_property
    def planform(self) -> Planform:
        return Planform(self.semispan, self.root_chord, self.tip_chord, self.le_sweep)

    @cached_property
    def control_surface(self) -> ControlSurface:
        return ControlSurface(self.hinge_fraction, self.cs_span_start, self.cs_span_end)

    @cached_property
    def mesh(self) -> Mesh:
        return build_mesh(self.planform, MeshSpec(self.n_span, self.n_chord, self.n_chord_surface, self.n_chord_aft,
                                                   tuple(self.span_stations)),
                          self.control_surface)

    @property
    def reference_semichord(self) -> float:
        return self.b_ref if self.b_ref > 0 else 0.5 * self.planform.mean_chord

    @property
    def ea_sweep(self) -> float:
        return self.planform.sweep_at(self.ea_fraction)

    # -- structure --------------------------------------------------------------------
    @cached_property
    def beam(self) -> BeamModel:
        pf = self.planform
        lam = self.ea_sweep
        L = pf.semispan / math.cos(lam)
        nodes = np.linspace(0.0, L, int(self.n_elements) + 1)
        eta = 0.5 * (nodes[1:] + nodes[:-1]) / L
        c = pf.chord(eta * pf.semispan)
        r = c / pf.root_chord
        cperp = c * math.cos(lam)
        m = self.mass_root * r**self.mass_exp
        return BeamModel(x0=self.ea_fraction * pf.root_chord, sweep=lam, nodes=nodes,
                         EI=self.EI_root * r**self.EI_exp, GJ=self.GJ_root * r**self.GJ_exp, m=m,
                         I_alpha=m * (self.gyration * cperp) ** 2,
                         e_cg=(self.cg_fraction - self.ea_fraction) * cperp)

    @cached_property
    def modes(self) -> Modes:
        return beam_modes(self.beam, int(self.n_modes))

    def modal_outputs(self) -> dict[str, np.ndarray]:
        """``tip_deflection``: vertical displacement (m, up) at mid-chord of the tip;
        ``root_bending_moment``: N·m, mode-displacement method (:func:`root_bending_moment`)."""
        pf = self.planform
        s = pf.semispan
        x_tip = float(pf.x_at(np.array([s]), 0.5)[0])
        z, _ = self.modes.evaluate(np.array([x_tip]), np.array([s]))
        return {"tip_deflection": z[:, 0], "root_bending_moment": root_bending_moment(self.modes.shapes)}

    def structure(self) -> StructuralModel:
        md = self.modes
        return StructuralModel(M=md.mass_matrix, K=md.stiffness_matrix, labels=md.labels)

    # -- aerodynamics -----------------------------------------------------------------
    def aic(self, mach: float) -> np.ndarray:
        """Symmetric doublet-lattice panel matrices at the wing's k table (cached on disk)."""
        mesh = self.mesh
        k = k_table(self.k_values)
        b = self.reference_semichord
        key = key_of("dlm-aic-v1", mesh.corners, mesh.j, mesh.l, mesh.p1, mesh.p3, mesh.area, mesh.chord,
                     float(mach), k, float(b))
        return cached_array("aic", key, lambda: panel_aic(mesh, mach, k, b))

    def tables(self, mach: float, aero: str | None = None) -> AeroTables:
        aero = self.check_aero(aero)
        k = k_table(self.k_values)
        b = self.reference_semichord
        if aero == "dlm":
            return generalized_forces(self.mesh, self.aic(mach), self.modes, mach, k, b)
        return strip_tables(self.planform, self.modes, mach, k, b, self.control_surface, int(self.n_strips))

    def fit_weights(self, k: np.ndarray) -> np.ndarray | None:
        """exp(-k / fit_k_scale): the fit follows the k range where the modes live (k of the
        highest mode at the match point is about 0.3-0.4 on ``newsom``) rather than the
        top of the table."""
        if self.fit_k_scale <= 0:
            return None
        return np.exp(-np.asarray(k) / self.fit_k_scale)

    def sweep_at(self, mach: float) -> dict:
        if self.sweep_mode == "density":
            return {"velocity": float(mach) * self.speed_of_sound}
        return {"density": self.fixed_density}
