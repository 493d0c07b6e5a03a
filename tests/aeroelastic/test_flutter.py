"""Flutter points against published numbers and between the two methods."""

import pytest

from flutter_env.aeroelastic.flutter import flutter_pk
from flutter_env.wings import GOLAND, NEWSOM, TypicalSection


def test_typical_section_hodges_pierce_pk():
    # Reference: Hodges & Pierce problem 5.5, U_F/(b ω_α) = 2.1839, ω_F/ω_α = 0.6490
    w = TypicalSection()
    fp = flutter_pk(w.structure(), w.tables(), density=w.density)
    assert fp.velocity / (w.semichord * w.omega_alpha) == pytest.approx(2.1839, rel=0.005)
    assert fp.omega / w.omega_alpha == pytest.approx(0.6490, rel=0.005)
    assert fp.k_reduced == pytest.approx(0.2972, rel=0.005)


def test_typical_section_hodges_pierce_rational_fit_root_locus():
    # Reference: same, within 2 % through the rational fit and the root locus
    w = TypicalSection()
    fp = w.model().flutter("rfa")
    assert fp.velocity == pytest.approx(2.1839, rel=0.02)
    assert fp.omega == pytest.approx(0.6490, rel=0.02)


def test_typical_section_mu_override_changes_flutter():
    # heavier section flutters at a higher speed index (classical trend, Bisplinghoff)
    light = flutter_pk(TypicalSection().structure(), TypicalSection().tables(), density=TypicalSection().density)
    w = TypicalSection().with_overrides(mu="40")
    heavy = flutter_pk(w.structure(), w.tables(), density=w.density)
    assert heavy.velocity > light.velocity


def test_goland_strip_theory_flutter():
    # Reference: Goland & Luke (1948) wing, published strip theory with exact Theodorsen at ρ = 1.225:
    # 136.95 m/s, 70.02 rad/s
    fp = flutter_pk(GOLAND.structure(), GOLAND.tables(0.0, "strip"), density=1.225)
    assert fp.velocity == pytest.approx(136.95, rel=0.02)
    assert fp.omega == pytest.approx(70.02, rel=0.02)


@pytest.mark.parametrize("mach", [0.7, 0.9])
def test_newsom_pk_and_root_locus_agree(newsom_models, mach):
    # Reference: the p-k solution on the tables (no rational fit) inside the project
    m = newsom_models[mach]
    rl = m.flutter("rfa")
    pk = m.flutter("pk")
    # (the paper's own two methods differ by 1.9 % and 2.3 % in q̄; this wing's by 3.7 % and
    # 0.8 %: the one-lag fit is shared by both Mach numbers)
    assert rl.qbar == pytest.approx(pk.qbar, rel=0.045)
    assert rl.omega == pytest.approx(pk.omega, rel=0.03)


def test_newsom_modes_match_paper():
    # Reference: the paper, five modes from 5.92 Hz to 59.30 Hz (first and fifth within 1 %),
    # modes 1 and 2 primary bending and torsion
    f = NEWSOM.modes.frequencies_hz
    assert len(f) == 5
    assert f[0] == pytest.approx(5.92, rel=0.01)
    assert f[-1] == pytest.approx(59.30, rel=0.01)
    assert NEWSOM.modes.labels[0].startswith("bending")
    assert NEWSOM.modes.labels[1].startswith("torsion")


@pytest.mark.parametrize("mach,target", [(0.9, 4908.0), (0.7, 6512.0)])
def test_newsom_frequency_domain_targets(newsom_models, mach, target):
    # Reference: the paper's "conventional" (frequency-domain) flutter q̄, and the wing's own
    # root locus of the rational fit (a second method): p-k within 6 % of both (the paper's
    # two methods differ by 1.9 % and 2.3 %)
    m = newsom_models[mach]
    pk = m.flutter("pk").qbar
    assert pk == pytest.approx(target, rel=0.06)
    assert pk == pytest.approx(m.flutter("rfa").qbar, rel=0.06)
