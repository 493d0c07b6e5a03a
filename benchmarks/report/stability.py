"""The stability study's report (:mod:`benchmarks.studies.stability`): the linearised loop margins
against the empirical ones, and where the paper's Q = 0 laws stand."""

from __future__ import annotations

import math

from benchmarks.report.format import fmt as _fmt
from flutter_env.records import markdown


def _emp(v, beyond: bool, end, unit_scale: float = 1.0, sign: str = "", first=1.0) -> str:
    if v is None:
        return f"< {sign}{first * unit_scale:g}"  # the first grid point fails already
    if beyond:
        return f"> {sign}{end * unit_scale:g}"
    return f"{v:.3g}"


def _lin(v, stable: bool, sign: str = "") -> str:
    """A linearised margin: ∞ where a stable loop has no crossover, 'unstable' where it is unstable."""
    return (f"{sign}∞" if stable else "unstable") if v is None else f"{v:.3g}"


def stability_report(res: dict) -> str:
    """Markdown of the module docstring."""
    table = margins_table(res["rows"], res["protocol"], res["gain_grid_db"], res["delay_grid_steps"])
    return "\n".join(["# Loop margins: linearised against empirical", "", table, paper_table(res["paper_laws"])]) + "\n"


def margins_table(rows: list[dict], p: dict, gain_grid_db, delay_grid_steps) -> str:
    """The linearised-against-empirical table of ``rows`` (:func:`benchmarks.studies.stability.run`'s)
    under protocol ``p``, the empirical margins read over ``gain_grid_db`` (dB) and
    ``delay_grid_steps`` (2-ms steps)."""
    lines = [f"At each Mach number's design point ({p['design_margin']} × q̄_F). Linearised: the sampled loop broken at "
             "the actuator command (no limit active). Empirical: survival of "
             f"{p['boundary_episodes']} × {p['boundary_duration_s']:g} s episodes (σ_w = 1 m/s, limited actuator) "
             "with a gain or a pure delay between the law's command and the actuator; the margin is the last grid "
             f"point (1 dB, one 2-ms step) whose Wilson 95 % lower bound of survival is ≥ {p['boundary_level']:g} "
             "('< 1': the first step fails; ∞: a stable loop with no crossover).", ""]
    header = ("law", "Mach", "GM up lin / emp (dB)", "GM down lin / emp (dB)", "delay lin / emp (ms)", "PM (deg)",
              "disk α", "robust boundary 6 dB / 45°", "robust, disk",
              "accelerometer loops: min GM up (dB) / min PM (deg) / multi-loop output disk α")
    cells = [_margins_row(r, gain_grid_db[-1], delay_grid_steps[-1]) for r in rows]
    return "\n".join(lines + markdown.table(header, cells))


def _margins_row(r: dict, gain_end_db: float, delay_end_steps: int) -> tuple:
    """One law's cells of :func:`margins_table`; a law without a command loop shows its note."""
    lin, e = r["linearised"], r.get("empirical") or {}
    c = lin.get("command", {})
    if not c:
        return (r["controller"], f"{r['mach']:g}", lin.get("note", "–")) + ("",) * 7
    st = c["stable"]
    sens = lin.get("sensors")
    sens_txt = "–"
    if sens:
        ups = [s["gain_margin_up_db"] for s in sens if s["stable"]]
        pms = [s["phase_margin_deg"] for s in sens if s["stable"]]
        sens_txt = (f"{min((u for u in ups if u is not None), default=math.inf):.3g} / "
                    f"{min((q for q in pms if q is not None), default=math.inf):.3g} / "
                    f"{_fmt(lin.get('output_disk_alpha'), '.3f')}")
    emp_up = _emp(e.get("gain_margin_up_db"), e.get("gain_up_beyond_grid"), gain_end_db) if e else "–"
    emp_dn = _emp(e.get("gain_margin_down_db"), e.get("gain_down_beyond_grid"), gain_end_db, sign="-") if e else "–"
    emp_dl = _emp(e.get("delay_margin_ms"), e.get("delay_beyond_grid"), delay_end_steps, 2.0) if e else "–"
    if e and not e.get("nominal_passes"):
        emp_up = emp_dn = emp_dl = f"fails unperturbed ({e['nominal_survivors']}/{e['episodes']})"
    return (r["controller"], f"{r['mach']:g}", f"{_lin(c['gain_margin_up_db'], st)} / {emp_up}",
            f"{_lin(c['gain_margin_down_db'], st, '-')} / {emp_dn}", f"{_lin(c['delay_margin_ms'], st)} / {emp_dl}",
            _lin(c["phase_margin_deg"], st), _fmt(c["disk_alpha"], ".3f"), _boundary(lin, "mil"),
            _boundary(lin, "disk"), sens_txt)


def _boundary(lin: dict, kind: str) -> str:
    """A robust boundary: its ratio, or what the loop misses at the design point (records made
    before the status existed: the ratio alone)."""
    r, status = lin.get(f"robust_{kind}_boundary_ratio"), lin.get(f"robust_{kind}_status")
    if r is None and status:
        return status
    return _fmt(r, ".3g")


def paper_table(paper_rows: list[dict]) -> str:
    """Where the paper's Q = 0 laws stand (:func:`paper_laws`'s rows)."""
    rows = [(r["controller"], f"{r['mach']:g}", f"{r['qbar_ratio']:g}", _lin(r["gain_margin_up_db"], r["stable"]),
             _lin(r["gain_margin_down_db"], r["stable"], "-"), _lin(r["phase_margin_deg"], r["stable"]),
             _lin(r["delay_margin_ms"], r["stable"]), _fmt(r["disk_alpha"], ".3f"),
             "yes" if r["meets_mil_spec"] else "no") for r in paper_rows]
    header = ("law", "Mach", "q̄/q̄_F", "GM up (dB)", "GM down (dB)", "PM (deg)", "delay (ms)", "disk α",
              "meets 6 dB / 45°")
    return "\n".join(["", "Where the paper stands: its Q = 0 laws on the reconstructed wing, loop at the command.", ""]
                     + markdown.table(header, rows))
