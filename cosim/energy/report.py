"""Reports of an energy audit: a text summary, ``report.md``, a self-contained ``report.html``.

``write_reports(DIR, audit, df, run)`` writes both files atomically (temporary
file, then rename) from the audit dict (:func:`cosim.energy.audit.audit`), the
recorded time series and the content of ``run.json``:

* ``report.md``: status, the passivity checks, and tables of ports, bonds and
  block balances, every number with 4 significant digits;
* ``report.html``: the same tables (PASS/FAIL coloured) and the figures,
  embedded as base64 PNG, with no external reference of any kind: energy per
  port over time, bond residuals, each group's supply against minus its initial
  storage (violations shaded red) and, for a ``LeeLiController`` block, the
  panels of the paper (joint angles master vs slave, coordination error, tip
  force magnitudes: the slave's against the human's scaled by the static
  prediction of the force ratio, with the measured ratio; flywheel energies with
  p(t), energy inflow and the controller's summed supply against kappa_c).

For a ``LeeLiController`` block both files also carry a *paper comparison*: the
quantities of :func:`cosim.teleop.paper_figures.paper_figures` measured on the
run beside what the paper reports, from the diagram's ``paper:`` section
(:mod:`cosim.diagram.schema`; "n/a" where it states nothing, and no paper column
without the section). The section and the controller's parameters are taken from
``run.json`` (keys ``paper`` and ``parameters``) when it carries them, else from
the diagram file ``run["diagram"]`` read again with the run's overrides (a note
says so when the file changed since the run).

A run that did not finish is said so at the top of both files.
"""

from __future__ import annotations

import base64
import html
import io
import math
from contextlib import contextmanager
from pathlib import Path

import numpy as np

from cosim.energy.audit import audit as compute
from cosim.energy.spec import AuditSpec, PortSpec
from cosim.files import atomic_path
from cosim.teleop.paper_figures import QUANTITIES, paper_figures

#: The block type whose panels (the paper's figures) the HTML report adds.
CONTROLLER_TYPE = "LeeLiController"

#: Resolution of the embedded figures [dots per inch]; fonts below are in points.
DPI = 100
_STYLE = {"font.size": 11, "axes.titlesize": 12, "axes.labelsize": 11,
          "legend.fontsize": 10, "xtick.labelsize": 10, "ytick.labelsize": 10,
          "figure.titlesize": 13, "axes.grid": True, "grid.alpha": 0.35}


def fmt(value) -> str:
    """A number with 4 significant digits ("{:.4g}"); "n/a" for None."""
    if value is None:
        return "n/a"
    if isinstance(value, bool):
        return "yes" if value else "no"
    if isinstance(value, (int, float, np.integer, np.floating)):
        return f"{float(value) + 0.0:.4g}"   # + 0.0: no "-0"
    return str(value)


# ============================================================================ content

def _diagram_name(run: dict) -> str:
    source = run.get("diagram")
    return Path(source).stem if source else "(diagram from a string)"


def _incomplete(run: dict) -> str | None:
    """The error line of a run that did not finish, None for a complete run."""
    status = run.get("status", "ok")
    if status == "ok":
        return None
    return f"{status}: {run.get('error') or 'no error recorded'}"


def check_rows(audit: dict) -> list[dict]:
    """One row per group check: group, check, passed, margin_J, t_min_s, violations (list),
    sampled_margin_J."""
    rows = []
    for group, g in audit.get("groups", {}).items():
        for check, c in g.get("checks", {}).items():
            rows.append({"group": group, "check": check, "passed": bool(c["passed"]),
                         "margin_J": c["margin_J"], "t_min_s": c["t_min_s"],
                         "violations": list(c.get("violations", [])),
                         "sampled_margin_J": c.get("sampled_margin_J")})
    return rows


def warning_lines(audit: dict) -> list[str]:
    """One line per failed coupling or balance check, with its cure."""
    out = []
    for name, b in audit.get("bonds", {}).items():
        c = b.get("checks", {}).get("coupling")
        if c and not c["passed"]:
            what = "created" if c["created_J"] > 0 else "destroyed"
            out.append(f"bond {name}: the sampled coupling {what} {fmt(abs(c['created_J']))} J, "
                       f"{fmt(100 * abs(c['fraction_of_net']))} % of the net transfer "
                       f"(tolerance {fmt(100 * c['tolerance'])} %); cure: a smaller time.step "
                       f"or a faster rate for the blocks of {' / '.join(b['ports'])}")
    for name, b in audit.get("blocks", {}).items():
        c = b.get("checks", {}).get("balance")
        if c and not c["passed"]:
            out.append(f"block {name}: energy delivered - storage change - dissipation = "
                       f"{fmt(c['residual_J'])} J, {fmt(100 * abs(c['fraction']))} % of the "
                       f"energy through its ports (tolerance {fmt(100 * c['tolerance'])} %)"
                       + _explained_by(audit, name))
    return out


def _explained_by(audit: dict, block: str) -> str:
    """Where a block's balance residual is the energy a bond's coupling created."""
    names = [n for n, b in audit.get("bonds", {}).items()
             if b.get("sides", {}).get("impedance", {}).get("port", "").split(".")[0] == block
             and b["sides"]["impedance"]["view"] == "balance"]
    return (f"; it is the energy bond {', '.join(names)} created (the block's own view is "
            "its balance)") if names else ""


def summary_text(audit: dict, run: dict) -> str:
    """The plain-text summary of an audit (what ``cosim audit DIR`` prints).

    One line per group check (PASS/FAIL, margin [J], time of the minimum,
    number of violation intervals), per port (sampled energy into the block
    [J]), per bond (energy the coupling created [J], its share of the net
    transfer, the coupling check), per block balance (residual [J], share of
    the energy through, the balance check), a warning with its cure for every
    failed coupling or balance check, then the run status.
    """
    lines = [f"energy audit of {_diagram_name(run)}"
             + (f" ({run['diagram']})" if run.get("diagram") else "")]
    problem = _incomplete(run)
    if problem:   # an error may span lines (what an FMU logged): continuation indented
        lines.append("RUN INCOMPLETE: " + problem.rstrip().replace("\n", "\n    "))
    rows = check_rows(audit)
    if rows:
        width = max(len(f"{r['group']}.{r['check']}") for r in rows)
        for r in rows:
            n = len(r["violations"])
            lines.append(f"check {r['group'] + '.' + r['check']:<{width}}  "
                         f"{'PASS' if r['passed'] else 'FAIL'}  margin {fmt(r['margin_J'])} J"
                         f"  min at t = {fmt(r['t_min_s'])} s  "
                         f"{n} violation interval{'' if n == 1 else 's'}")
    else:
        lines.append("check (none: the diagram declares no audit.groups)")
    ports = audit.get("ports", {})
    width = max((len(p) for p in ports), default=0)
    for name, p in ports.items():
        lines.append(f"port  energy into {name:<{width}}  {fmt(p['energy_J'])} J")
    bonds = audit.get("bonds", {})
    width = max((len(b) for b in bonds), default=0)
    for name, b in bonds.items():
        c = b.get("checks", {}).get("coupling")
        verdict = f"  coupling {'PASS' if c['passed'] else 'FAIL'}" if c else ""
        net = f" ({fmt(100 * c['fraction_of_net'])} % of net {fmt(b['net_J'])} J)" if c else ""
        lines.append(f"bond  {name:<{width}}  created {fmt(b['residual_J'])} J{net}{verdict}")
    blocks = audit.get("blocks", {})
    width = max((len(b) for b in blocks), default=0)
    for name, b in blocks.items():
        c = b.get("checks", {}).get("balance")
        verdict = f"  balance {'PASS' if c['passed'] else 'FAIL'}" if c else ""
        lines.append(f"block {name:<{width}}  balance residual {fmt(b['balance_residual_J'])} J"
                     f"  ({fmt(100 * b['balance_fraction'])} % of through){verdict}")
    lines += [f"warning: {w}" for w in warning_lines(audit)]
    summary = audit.get("summary", {})
    failed = summary.get("failed", [])
    count = summary.get("checks", len(rows))
    lines.append(f"checks: {count}, " + (f"FAILED: {', '.join(failed)}" if failed
                                          else "all passed" if count else "none to pass"))
    warned = summary.get("warnings", [])
    if warned:
        lines.append(f"coupling and balance checks failed: {', '.join(warned)}")
    lines.append(f"status: {run.get('status', 'ok')}")
    return "\n".join(lines) + "\n"


def _tables(audit: dict) -> dict:
    """The report's tables as (header, rows of cells); cells are strings."""
    checks = [[r["group"], r["check"], "PASS" if r["passed"] else "FAIL", fmt(r["margin_J"]),
               fmt(r["t_min_s"]), str(len(r["violations"])), fmt(r["sampled_margin_J"])]
              for r in check_rows(audit)]
    ports = [[name, p["block"], p["kind"], p.get("output", "moving"), fmt(p["energy_J"]),
              fmt(p["exact_energy_J"]), p.get("view", "meter"), fmt(p.get("view_energy_J"))]
             for name, p in audit.get("ports", {}).items()]
    bonds = []
    for name, b in audit.get("bonds", {}).items():
        c = b.get("checks", {}).get("coupling", {})
        sides = b.get("sides", {})
        views = " / ".join(f"{sides[s]['port']} ({sides[s]['view']})"
                           for s in ("admittance", "impedance") if s in sides)
        bonds.append([name, views or " / ".join(b["ports"]), fmt(b.get("transfer_J")),
                      fmt(b.get("net_J")), fmt(b["through_J"]), fmt(b["residual_J"]),
                      fmt(c.get("fraction_of_net")), fmt(b.get("metered_residual_J")),
                      ("PASS" if c["passed"] else "FAIL") if c else "n/a"])
    blocks = [[name, fmt(b["energy_in_J"]), fmt(b["stored_change_J"]), fmt(b["dissipated_J"]),
               fmt(b["balance_residual_J"]), fmt(b["balance_fraction"]),
               ("PASS" if b["checks"]["balance"]["passed"] else "FAIL")
               if "checks" in b else "n/a"]
              for name, b in audit.get("blocks", {}).items()]
    return {
        "checks": (["group", "check", "passed", "margin_J", "t_min_s", "violations",
                    "sampled_margin_J"], checks),
        "ports": (["port", "block", "kind", "output", "sampled_J", "exact_J", "view",
                   "view_J"], ports),
        "bonds": (["bond", "admittance / impedance (view)", "transfer_J", "net_J", "through_J",
                   "created_J", "fraction_of_net", "metered_residual_J", "coupling"], bonds),
        "blocks": (["block", "energy_in_J", "stored_change_J", "dissipated_J",
                    "balance_residual_J", "fraction_of_through", "balance"], blocks),
    }


_SECTIONS = (
    ("checks", "Passivity checks",
     ("Weighted supply through each group's boundary, as the neighbours delivered it, plus "
      "its initial storage, at every sample: the margin is the minimum, t_min_s its time, "
      "violations the number of intervals below zero; sampled_margin_J is the same minimum "
      "on the group's own sampled ports."),
     "No checks: the diagram declares no `audit.groups`."),
    ("ports", "Ports",
     ("Sampled energy into each block through each power port (input held, output moving "
      "or held as the block's waveform is); exact is the block's own integral where it "
      "keeps one; view is the block's own account of the port that the bonds use (exact, "
      "balance: storage change + dissipation of a passive one-port, or meter)."),
     "No power ports."),
    ("bonds", "Bonds",
     ("Transfer = what the admittance side integrated (its view); created = impedance view "
      "+ admittance view, the energy the sampled coupling created (> 0) or destroyed (< 0), "
      "as a fraction of the net transfer (the largest |transfer|); the coupling check "
      "passes within its tolerance. Metered residual: both sides' sampled views, which "
      "under Gauss-Seidel agree by summation by parts and hide the created energy."),
     "No bonds."),
    ("blocks", "Block balances",
     ("Energy delivered (the bond's transfer at a bonded port; the sampled energy where "
      "the block's view of the port is its own balance) - change of storage - "
      "dissipation, as a fraction of the energy through the block's ports."),
     "No block declares its stored energy."),
)


def _run_facts(run: dict) -> list[str]:
    time = run.get("time") or {}
    facts = []
    if run.get("diagram"):
        facts.append(f"diagram: {run['diagram']}")
    if time:
        facts.append(f"time: {fmt(time.get('start'))} to {fmt(time.get('stop'))} s, "
                     f"step {fmt(time.get('step'))} s")
    if run.get("algorithm"):
        facts.append(f"algorithm: {run['algorithm']}")
    if run.get("steps") is not None:
        facts.append(f"steps: {run['steps']}, samples: {run.get('samples', 'n/a')}")
    if run.get("status", "ok") != "ok" and run.get("samples") and time.get("step"):
        last = (time.get("start") or 0.0) + (run["samples"] - 1) * time["step"] \
            * run.get("record_every", 1)
        facts.append(f"recorded up to t = {fmt(last)} s of the planned {fmt(time.get('stop'))} s")
    if run.get("overrides"):
        facts.append("overrides: " + ", ".join(f"{k}={v}" for k, v in run["overrides"].items()))
    return facts


# ============================================================================ the paper

#: Keys of a diagram's ``paper:`` section passed on to paper_figures as they are.
_PAPER_OPTIONS = ("contact_end", "after", "window_s", "threshold_fraction", "threshold_min_N")
#: The controller parameters the comparison uses.
_CONTROLLER_PARAMETERS = ("rho", "master_model", "slave_model", "D_max")
#: Intervals shown per cell before "and N more".
_SHOWN_INTERVALS = 6


def _diagram_context(run: dict) -> dict:
    """The ``paper:`` section and the blocks' parameters of the run's diagram.

    From ``run.json`` when it carries ``paper`` / ``parameters``; else from the
    diagram file, loaded again (YAML, includes, the run's overrides: no plan, no
    FMU). Returns ``{"paper": dict or None, "parameters": {block: dict},
    "notes": [str]}``.
    """
    context = {"paper": run.get("paper"), "parameters": dict(run.get("parameters") or {}),
               "notes": []}
    if "paper" in run and "parameters" in run:
        return context
    source = run.get("diagram")
    if not source:
        return context
    if not Path(source).exists():
        context["notes"].append(f"the diagram file {source} is gone: no paper section read")
        return context
    try:
        from cosim.diagram.load import load
        diagram = load(source, run.get("overrides") or None)
    except Exception as error:   # a report is written whatever the file now holds
        first = str(error).strip().splitlines()[0] if str(error).strip() else type(error).__name__
        context["notes"].append(f"the diagram {source} could not be read again ({first}): "
                                "no paper section read")
        return context
    data = diagram.doc.data
    if "paper" not in run:
        context["paper"] = data.get("paper")
    if "parameters" not in run:
        context["parameters"] = {name: dict(b.get("parameters") or {})
                                 for name, b in (data.get("blocks") or {}).items()
                                 if isinstance(b, dict)}
    if run.get("diagram_sha256") and diagram.digest() != run["diagram_sha256"]:
        context["notes"].append(f"the diagram {source} changed since the run: its paper "
                                "section and parameters are read as they are now")
    return context


def _controller_parameters(given: dict) -> dict:
    """rho and the models of a Lee & Li controller: the diagram's values over its defaults."""
    try:
        from cosim.teleop.controller import LeeLiController
        out = {p.name: p.default for p in LeeLiController.parameters
               if p.name in _CONTROLLER_PARAMETERS}
    except Exception:   # pragma: no cover - the block type always imports in this package
        out = {}
    out.update({k: v for k, v in (given or {}).items() if k in _CONTROLLER_PARAMETERS})
    return out


def paper_comparisons(audit: dict, df, run: dict, parameters: dict | None = None) -> dict:
    """For every ``LeeLiController`` block: its paper figures and what the paper claims.

    Returns
    -------
    dict
        Block name -> ``{"ours": paper_figures(...), "paper": the diagram's paper
        section or None, "claims": dict, "notes": [str]}``; empty without a
        controller or with fewer than two samples.
    """
    controllers = [b for b, kind in (run.get("block_types") or {}).items()
                   if kind == CONTROLLER_TYPE]
    if not controllers or df is None or len(df) < 2:
        return {}
    context = _diagram_context(run)
    paper = context["paper"] if isinstance(context["paper"], dict) else None
    out = {}
    for controller in controllers:
        mine = paper if paper and paper.get("controller", controller) == controller else None
        given = _controller_parameters(context["parameters"].get(controller, {}))
        if parameters and parameters.get("rho") is not None:
            given["rho"] = float(parameters["rho"])
        # the controller's models (its parameters over its defaults) give the link lengths
        options = {k: mine[k] for k in _PAPER_OPTIONS if mine and mine.get(k) is not None}
        ours = paper_figures(df, controller, run=run, parameters=given, **options)
        out[controller] = {"ours": ours, "paper": mine,
                           "claims": dict((mine or {}).get("claims") or {}),
                           "notes": list(context["notes"])}
    return out


def _intervals_text(value: list) -> str:
    if not value:
        return "never"
    shown = ", ".join(f"[{fmt(a)}, {fmt(b)}]" for a, b in value[:_SHOWN_INTERVALS])
    more = len(value) - _SHOWN_INTERVALS
    return shown + (f" and {more} more" if more > 0 else "")


def _is_intervals(value) -> bool:
    return (isinstance(value, (list, tuple))
            and all(isinstance(v, (list, tuple)) and len(v) == 2 for v in value))


def ours_text(key: str, value, basis: dict) -> str:
    """A measured quantity as a table cell."""
    if value is None:
        why = basis.get("unavailable", {}).get(key)
        if why:
            return f"n/a ({why})"
        return "never" if key.endswith("_empty_s") else "n/a"
    if key in ("unstable_s", "p_off_s"):
        return _intervals_text(value)
    if isinstance(value, (list, tuple)):
        return ", ".join(fmt(v) for v in value)
    return fmt(value)


def claim_text(value) -> str:
    """What the paper says, as a table cell: "n/a" when it says nothing."""
    if value is None:
        return "n/a"
    if isinstance(value, str):
        return value
    if _is_intervals(value):
        return _intervals_text(value)
    if isinstance(value, (list, tuple)):
        return "[" + ", ".join(fmt(v) for v in value) + "]"
    return fmt(value)


_UNITS = {"s": "s", "deg": "deg (link 1, link 2)", "-": "-"}


def comparison_table(entry: dict) -> tuple[list, list]:
    """(header, rows) of one controller's paper comparison: ours | the paper's."""
    ours, claims = entry["ours"], entry["claims"]
    with_paper = entry["paper"] is not None
    figure = (entry["paper"] or {}).get("figure")
    header = ["quantity", "unit", "ours"] + (
        [f"paper ({figure})" if figure else "paper"] if with_paper else []) + ["definition"]
    rows = []
    for key, unit, definition in QUANTITIES:
        row = [key, _UNITS.get(unit, unit), ours_text(key, ours.get(key), ours["basis"])]
        if with_paper:
            row.append(claim_text(claims.get(key)))
        rows.append(row + [definition])
    return header, rows


def comparison_caption(controller: str, entry: dict) -> str:
    paper = entry["paper"]
    if paper is None:
        return (f"Paper comparison, {controller}: ours only (the diagram has no paper: "
                "section)")
    figure = paper.get("figure")
    return f"Paper comparison, {controller}: ours vs the paper's {figure or '(figure not named)'}"


def comparison_notes(entry: dict) -> list[str]:
    """What the measured values rest on: windows, threshold, rho, links, caveats."""
    b = entry["ours"]["basis"]
    notes = []
    if "contact_start_s" in b:
        notes.append(f"contact phase {fmt(b['contact_start_s'])} to {fmt(b['contact_end_s'])} s "
                     f"(start: |f_slave| > {fmt(b['contact_N'])} N; end: "
                     f"{b['contact_end_from']}); settled window from {fmt(b['after_s'])} s; "
                     f"final window {fmt(b['final_window_s'][0])} to "
                     f"{fmt(b['final_window_s'][1])} s")
        notes.append(f"unstable: peak-to-peak of |f_slave| over {fmt(b['window_s'])} s above "
                     f"{fmt(b.get('threshold_N'))} N (median over the contact phase "
                     f"{fmt(b.get('median_N'))} N)")
    notes.append(f"forces: master {', '.join(b['master_force'])}, slave "
                 f"{', '.join(b['slave_force'])}")
    if b.get("rho") is not None:
        notes.append(f"prediction: rho = {fmt(b['rho'])} ({b['rho_from']}), links master "
                     f"{', '.join(fmt(v) for v in b['master_links'] or ())} m, slave "
                     f"{', '.join(fmt(v) for v in b['slave_links'] or ())} m "
                     f"({b['links_from']})")
    if b.get("D_max") is not None:
        notes.append(f"region C: D_max = {fmt(b['D_max'])} N m "
                     + ("bounds" if b["D_max_bounds_F_E"] else "does NOT bound")
                     + f" the largest |F_E| of the run, {fmt(entry['ours']['F_E_max_Nm'])} N m "
                     "(assumption (40))")
    paper = entry["paper"] or {}
    if paper.get("description"):
        notes.append(f"paper: {paper['description']}")
    return notes + entry["notes"]


def _comparison_markdown(comparisons: dict) -> list[str]:
    out = []
    for controller, entry in comparisons.items():
        header, rows = comparison_table(entry)
        out += [f"## {comparison_caption(controller, entry)}", ""]
        out += [f"- {n}" for n in comparison_notes(entry)] + [""]
        out.append("| " + " | ".join(header) + " |")
        out.append("|" + "|".join("---" for _ in header) + "|")
        out += ["| " + " | ".join(c.replace("|", "\\|") for c in row) + " |" for row in rows]
        out.append("")
    return out


def _comparison_html(comparisons: dict) -> list[str]:
    parts = []
    for controller, entry in comparisons.items():
        header, rows = comparison_table(entry)
        caption = comparison_caption(controller, entry)
        parts.append(f"<h2>{html.escape(caption)}</h2>")
        parts.append('<ul class="facts">' + "".join(f"<li>{html.escape(n)}</li>"
                                                    for n in comparison_notes(entry)) + "</ul>")
        parts.append(_html_table(header, rows, caption=caption))
    return parts


def markdown_report(audit: dict, run: dict, df=None, parameters: dict | None = None,
                    comparisons: dict | None = None) -> str:
    """The content of ``report.md``; with ``df``, the paper comparison of a Lee & Li run."""
    if comparisons is None:
        comparisons = paper_comparisons(audit, df, run, parameters) if df is not None else {}
    out = [f"# Energy report: {_diagram_name(run)}", ""]
    problem = _incomplete(run)
    if problem:
        error = (run.get("error") or problem).rstrip()
        first, _, rest = error.partition("\n")
        out += [f"> **RUN INCOMPLETE: {first}**", ">",
                f"> status `{run.get('status')}`: the audit covers only what was recorded.", ""]
        if rest:
            out += ["```text", error, "```", ""]
    out += [f"**Status:** {run.get('status', 'ok')}", ""]
    out += [f"- {fact}" for fact in _run_facts(run)] + [""]
    tables = _tables(audit)
    for key, title, note, empty in _SECTIONS:
        header, rows = tables[key]
        out += [f"## {title}", "", note, ""]
        if not rows:
            out += [empty, ""]
            continue
        out.append("| " + " | ".join(header) + " |")
        out.append("|" + "|".join("---" for _ in header) + "|")
        out += ["| " + " | ".join(c.replace("|", "\\|") for c in row) + " |" for row in rows]
        out.append("")
        if key == "checks":
            for r in check_rows(audit):
                if r["violations"]:
                    shown = ", ".join(f"[{fmt(a)}, {fmt(b)}] s" for a, b in r["violations"][:10])
                    more = len(r["violations"]) - 10
                    out += [f"Violations of {r['group']}.{r['check']}: {shown}"
                            + (f" and {more} more" if more > 0 else ""), ""]
    out += _comparison_markdown(comparisons)
    out += ["## Summary", "", "```text", summary_text(audit, run).rstrip("\n"), "```", ""]
    return "\n".join(out)


# ============================================================================ figures

@contextmanager
def _figure(**kwargs):
    """A figure outside pyplot (no global state, nothing to close), in the report's style.

    The Agg canvas renders it, whatever backend the session uses.
    """
    import matplotlib
    from matplotlib.backends.backend_agg import FigureCanvasAgg
    from matplotlib.figure import Figure

    with matplotlib.rc_context(_STYLE):
        fig = Figure(dpi=DPI, layout="constrained", **kwargs)
        FigureCanvasAgg(fig)
        try:
            yield fig
        finally:
            fig.clear()


def _png(fig) -> str:
    buffer = io.BytesIO()
    fig.savefig(buffer, format="png", dpi=DPI, metadata={"Software": None})
    return base64.b64encode(buffer.getvalue()).decode("ascii")


def _series(audit: dict, df, run: dict) -> dict:
    """The audit's time series; recomputed from the recording if the audit dict lacks them."""
    series = audit.get("series")
    if series is not None and "time" in series:
        return series
    spec = run.get("audit_spec")
    if spec is None or df is None or len(df) < 2:
        return {"time": np.asarray(df["time"]) if df is not None else np.zeros(0)}
    return compute(np.asarray(df["time"], dtype=float),
                   lambda c: np.asarray(df[c], dtype=float), AuditSpec.from_dict(spec))["series"]


def _fig_ports(series: dict, audit: dict, run: dict) -> str:
    """One line per port; both sides of a bond share a colour, impedance sides dashed."""
    t = series["time"]
    sign = {p["name"]: p["sign"] for p in (run.get("audit_spec") or {}).get("ports", [])}
    ordered = [p for b in audit.get("bonds", {}).values() for p in b["ports"]]
    ordered += [p for p in audit.get("ports", {}) if p not in ordered]
    colour, pairs = {}, 0
    for b in audit.get("bonds", {}).values():
        for p in b["ports"]:
            colour[p] = f"C{pairs % 10}"
        pairs += 1
    for p in ordered:
        if p not in colour:
            colour[p] = f"C{pairs % 10}"
            pairs += 1
    with _figure(figsize=(11, 5)) as fig:
        ax = fig.add_subplot()
        for name in ordered:
            if f"port:{name}" in series:
                ax.plot(t, series[f"port:{name}"], label=name, color=colour[name],
                        lw=1.6 if sign.get(name, 1.0) > 0 else 1.4,
                        ls="-" if sign.get(name, 1.0) > 0 else "--")
        ax.set(title="Energy per port over time (into the block)", xlabel="time [s]",
               ylabel="cumulative energy in [J]")
        fig.legend(loc="outside right upper", title="one colour per bond;\ndashed: impedance side")
        return _png(fig)


def _fig_bonds(audit: dict) -> str:
    bonds = audit["bonds"]
    names = list(bonds)
    residual = np.array([bonds[n]["residual_J"] for n in names])
    with _figure(figsize=(10, 4.5)) as fig:
        ax = fig.add_subplot()
        colours = ["tab:red" if r > 0 else "tab:blue" for r in residual]
        bars = ax.bar(names, residual, color=colours)
        labels = []
        for n, r in zip(names, residual):
            c = bonds[n].get("checks", {}).get("coupling")
            labels.append(f"{fmt(r)} J\n{fmt(100 * c['fraction_of_net'])} % of net, "
                          f"{'PASS' if c['passed'] else 'FAIL'}" if c else f"{fmt(r)} J")
        ax.bar_label(bars, labels=labels, padding=3, fontsize=10)
        ax.axhline(0.0, color="black", lw=0.8)
        span = float(np.max(np.abs(residual))) if residual.size else 0.0
        span = span if span > 0 else 1.0
        ax.set_ylim(min(0.0, residual.min()) - 0.45 * span, max(0.0, residual.max()) + 0.45 * span)
        ax.set(title="Bond residuals (energy created by the sampled coupling)",
               xlabel="bond", ylabel="residual [J]")
        from matplotlib.patches import Patch
        ax.legend(handles=[Patch(color="tab:red", label="residual > 0: energy created"),
                           Patch(color="tab:blue", label="residual < 0: energy destroyed")],
                  loc="upper left")
        return _png(fig)


def _fig_group(name: str, group: dict, series: dict, base_step: float) -> str:
    """Supply against -initial storage (top) and the supply alone, zoomed (bottom)."""
    t = series["time"]
    supply = series[f"group:{name}"]
    floor = -group["initial_storage_J"]
    verdicts = [f"{check} {'PASS' if c['passed'] else 'FAIL'}"
                for check, c in group["checks"].items()]
    weights = ", ".join(f"{p} x {fmt(w)}" for p, w in group.get("weights", {}).items())
    with _figure(figsize=(10, 6.5)) as fig:
        axes = fig.subplots(2, 1, sharex=True, height_ratios=[3, 2])
        for k, ax in enumerate(axes):
            ax.plot(t, supply, lw=1.6, color="tab:blue",
                    label="weighted supply S(t), as the neighbours delivered it")
            if f"group_sampled:{name}" in series:
                ax.plot(t, series[f"group_sampled:{name}"], lw=1.1, color="tab:orange",
                        ls=":", label="as the group's own ports metered it")
            if k == 0:
                ax.axhline(floor, color="black", ls="--", lw=1.2,
                           label=f"-initial storage = {fmt(floor)} J")
            shaded = False
            for c in group["checks"].values():
                for a, b in c["violations"]:
                    ax.axvspan(a, b + base_step, color="red", alpha=0.25,
                               label=None if shaded else "violation: S < -initial storage")
                    shaded = True
            ax.set_ylabel("energy [J]")
            ax.legend(loc="best")
        axes[0].set_title(f"Group '{name}': supply vs -initial storage ({'; '.join(verdicts)})"
                          + (f"\nweights: {weights}" if weights else ""))
        axes[1].set_title(f"zoom on S(t): min {fmt(float(np.min(supply)))} J, "
                          f"final {fmt(float(supply[-1]))} J")
        axes[1].set_xlabel("time [s]")
        return _png(fig)


# ---------------------------------------------------------------------------- Lee & Li

def _owner(audit: dict, port: str) -> str:
    entry = audit.get("ports", {}).get(port)
    return entry["block"] if entry else port.split(".", 1)[0]


def _partners(audit: dict, run: dict) -> dict:
    bonds = {n: b["ports"] for n, b in audit.get("bonds", {}).items()} or run.get("bonds", {})
    partner = {}
    for a, b in bonds.values():
        partner[a], partner[b] = b, a
    return partner


def _effort_columns(run: dict, port: str) -> list:
    """The effort columns of a port."""
    for p in (run.get("audit_spec") or {}).get("ports", []):
        if p["name"] == port:
            return list(PortSpec(**p).effort)
    return []


def _teleop_roles(controller: str, audit: dict, run: dict) -> dict:
    """Which blocks and ports play master, slave, human and environment around a controller."""
    partner = _partners(audit, run)
    roles = {}
    for side, other in (("master", "human"), ("slave", "environment")):
        actuator = partner.get(f"{controller}.{side}")
        if actuator is None:
            continue
        robot = _owner(audit, actuator)
        roles[side] = robot
        tips = [p for p, e in audit.get("ports", {}).items()
                if e["block"] == robot and p != actuator and p in partner]
        tips.sort(key=lambda p: audit["ports"][p]["kind"] != "LinearMechanicalPort")
        if tips:
            roles[f"{side}_tip"] = tips[0]
            roles[f"{other}_port"] = partner[tips[0]]
            roles[other] = _owner(audit, partner[tips[0]])
    return roles


def _rho(parameters: dict | None, audit: dict, roles: dict) -> tuple:
    """(rho, where it came from), or (None, None): given, else a group weight on the master tip."""
    if parameters and parameters.get("rho") is not None:
        return float(parameters["rho"]), "given"
    for g in audit.get("groups", {}).values():
        if roles.get("master_tip") in g.get("weights", {}):
            return float(g["weights"][roles["master_tip"]]), "group weight"
    return None, None


def _controller_period(df, controller: str) -> int:
    """The controller's sample period in recorded samples: gcd of where its outputs change."""
    columns = [c for c in df.columns if c.startswith(f"{controller}.")
               and c.split(".", 1)[1].split("[")[0] in ("tau_master", "tau_slave", "kappa_c",
                                                        "s_c")]
    if not columns or len(df) < 2:
        return 1
    values = df[columns].to_numpy(dtype=float)
    changes = np.flatnonzero(np.any(np.diff(values, axis=0) != 0.0, axis=1)) + 1
    return int(np.gcd.reduce(changes)) if changes.size else 1


def _teleop_figures(controller: str, audit: dict, df, run: dict, series: dict,
                    parameters: dict | None, comparison: dict | None = None
                    ) -> list[tuple[str, str]]:
    """(title, base64 PNG) of the paper's panels for one controller; missing signals skip."""
    t = np.asarray(df["time"], dtype=float)
    col = df.columns
    roles = _teleop_roles(controller, audit, run)
    master, slave = roles.get("master"), roles.get("slave")
    figures = []
    deg = 180.0 / math.pi
    rho, source = _rho(parameters, audit, roles)
    ours = (comparison or {}).get("ours") or {}
    basis = ours.get("basis", {})
    if rho is None and basis.get("rho") is not None:
        rho, source = float(basis["rho"]), basis["rho_from"]

    if master and slave and all(f"{b}.q[{i}]" in col for b in (master, slave) for i in (0, 1)):
        with _figure(figsize=(10, 6)) as fig:
            axes = fig.subplots(2, 1, sharex=True)
            for i, ax in enumerate(axes):
                ax.plot(t, df[f"{master}.q[{i}]"] * deg, lw=1.6, label=f"master {master}.q[{i}]")
                ax.plot(t, df[f"{slave}.q[{i}]"] * deg, lw=1.4, ls="--",
                        label=f"slave {slave}.q[{i}]")
                ax.set_ylabel(f"joint {i + 1} angle [deg]")
                ax.legend(loc="best")
            axes[-1].set_xlabel("time [s]")
            fig.suptitle("Joint angles, master vs slave (Fig. 5/7 style)")
            figures.append(("Joint angles", _png(fig)))

    if all(f"{controller}.qE[{i}]" in col for i in (0, 1)):
        with _figure(figsize=(10, 4.5)) as fig:
            ax = fig.add_subplot()
            for i in (0, 1):
                ax.plot(t, df[f"{controller}.qE[{i}]"] * deg, lw=1.5,
                        label=f"qE[{i}] (joint {i + 1})")
            ax.set(title=f"Coordination error qE (7), {controller}", xlabel="time [s]",
                   ylabel="coordination error [deg]")
            ax.legend(loc="best")
            figures.append(("Coordination error", _png(fig)))

    f1_cols = basis.get("master_force") or (
        _effort_columns(run, roles["human_port"]) if "human_port" in roles else [])
    f2_cols = basis.get("slave_force") or (
        _effort_columns(run, roles["environment_port"]) if "environment_port" in roles else [])
    if f1_cols and f2_cols and all(c in col for c in f1_cols + f2_cols):
        f1 = np.linalg.norm(np.column_stack([df[c] for c in f1_cols]), axis=1)
        f2 = np.linalg.norm(np.column_stack([df[c] for c in f2_cols]), axis=1)
        predicted, measured = ours.get("predicted_ratio"), ours.get("force_ratio")
        with _figure(figsize=(10, 4.5)) as fig:
            ax = fig.add_subplot()
            if predicted is not None:
                scale, what = predicted, f"predicted ratio {fmt(predicted)}"
            elif rho is not None:
                scale, what = rho, f"rho = {fmt(rho)} ({source}; no static prediction)"
            else:
                scale, what = 1.0, "unscaled (no prediction, rho unknown)"
            ax.plot(t, scale * f1, lw=1.6,
                    label=f"{fmt(scale)} x |f_master|, the human on the master ({what})")
            ax.plot(t, f2, lw=1.4, ls="--",
                    label="|f_slave|, the slave's contact force")
            window = basis.get("final_window_s")
            if window and measured is not None:
                ax.axvspan(window[0], window[1], color="tab:green", alpha=0.15,
                           label=f"final window: measured ratio {fmt(measured)}")
            ax.set(title=("Tip force magnitudes: |f_slave| vs the predicted ratio x |f_master|"
                          f"\nmeasured |f_slave|/|f_master| = {fmt(measured)}, static "
                          f"prediction = {fmt(predicted)}"
                          + (f", rho = {fmt(rho)}" if rho is not None else "")),
                   xlabel="time [s]", ylabel="force [N]")
            ax.legend(loc="best")
            figures.append(("Tip forces", _png(fig)))

    if all(f"{controller}.{n}" in col for n in ("E_locked", "E_shape", "p")):
        with _figure(figsize=(10, 4.5)) as fig:
            ax = fig.add_subplot()
            ax.plot(t, df[f"{controller}.E_locked"], lw=1.6, label="E_locked (locked flywheel)")
            ax.plot(t, df[f"{controller}.E_shape"], lw=1.6, label="E_shape (shape flywheel)")
            ax.set(title=f"Flywheel energies and switching p(t) (69), {controller}",
                   xlabel="time [s]", ylabel="flywheel energy [J]")
            twin = ax.twinx()
            twin.grid(False)
            twin.plot(t, df[f"{controller}.p"], lw=1.2, color="tab:gray", ls=":", label="p(t)")
            twin.set_ylabel("p [-]")
            lo, hi = float(np.min(df[f"{controller}.p"])), float(np.max(df[f"{controller}.p"]))
            twin.set_ylim(min(lo, 0.0) - 0.1, max(hi, 1.0) + 0.1)
            handles = ax.get_legend_handles_labels()
            more = twin.get_legend_handles_labels()
            ax.legend(handles[0] + more[0], handles[1] + more[1], loc="best")
            figures.append(("Flywheel energies", _png(fig)))

    ports_known = all(f"port:{roles.get(k)}" in series for k in ("master_tip", "slave_tip"))
    supply_known = all(f"{controller}.{n}" in col for n in ("s_c", "kappa_c"))
    if ports_known or supply_known:
        with _figure(figsize=(10, 7.5)) as fig:
            axes = fig.subplots(2, 1, sharex=True)
            ax = axes[0]
            if ports_known:
                e_h = series[f"port:{roles['master_tip']}"]
                e_e = series[f"port:{roles['slave_tip']}"]
                w = rho if rho is not None else 1.0
                ax.plot(series["time"], w * e_h, lw=1.6,
                        label=(f"human side, {'rho x ' if rho is not None else ''}"
                               f"into {roles['master_tip']}"))
                ax.plot(series["time"], e_e, lw=1.6,
                        label=f"environment side, into {roles['slave_tip']}")
                ax.plot(series["time"], w * e_h + e_e, lw=1.2, color="black", ls="--",
                        label="sum")
                ax.legend(loc="best")
            ax.set(title="Energy inflow into the teleoperator"
                         + (f" (rho = {fmt(rho)}, {source})" if rho is not None
                            else " (human side unscaled: rho unknown)"),
                   ylabel="cumulative energy [J]")
            ax = axes[1]
            if supply_known:
                s_c = np.asarray(df[f"{controller}.s_c"], dtype=float)
                kappa = np.asarray(df[f"{controller}.kappa_c"], dtype=float)
                S = np.concatenate([[0.0], np.cumsum(s_c[:-1] * np.diff(t))])
                period = _controller_period(df, controller)
                gap = float(np.max((S + kappa - kappa[0])[::period]))
                ax.plot(t, S, lw=1.6, label="summed supply S(t) = sum s_c dt")
                ax.plot(t, kappa[0] - kappa, lw=1.4, ls="--",
                        label=f"kappa_c(0) - kappa_c(t), kappa_c(0) = {fmt(kappa[0])} J")
                ax.set_title("Controller: summed supply vs storage spent (S <= kappa_c(0) - "
                             f"kappa_c);\nmax of S + kappa_c - kappa_c(0) at its samples "
                             f"(every {period} recorded) = {fmt(gap)} J")
                ax.legend(loc="best")
            ax.set(xlabel="time [s]", ylabel="energy [J]")
            figures.append(("Energy inflow", _png(fig)))
    return figures


def figures(audit: dict, df, run: dict, parameters: dict | None = None,
            comparisons: dict | None = None) -> list[tuple[str, str]]:
    """(title, base64 PNG) of every figure of the HTML report, in order."""
    if df is None or len(df) < 2:
        return []
    if comparisons is None:
        comparisons = paper_comparisons(audit, df, run, parameters)
    series = _series(audit, df, run)
    if len(series.get("time", ())) < 2:
        return []
    base_step = float((run.get("time") or {}).get("step") or 0.0)
    out = []
    if audit.get("ports"):
        out.append(("Energy per port over time", _fig_ports(series, audit, run)))
    if audit.get("bonds"):
        out.append(("Bond residuals", _fig_bonds(audit)))
    for name, group in audit.get("groups", {}).items():
        if f"group:{name}" in series:
            out.append((f"Group {name}: supply vs -initial storage",
                        _fig_group(name, group, series, base_step)))
    for block, kind in (run.get("block_types") or {}).items():
        if kind == CONTROLLER_TYPE:
            out += [(f"{title} ({block})", png) for title, png in
                    _teleop_figures(block, audit, df, run, series, parameters,
                                    comparisons.get(block))]
    return out


# ============================================================================ HTML

_CSS = """
body { font-family: system-ui, -apple-system, "Segoe UI", Roboto, Helvetica, Arial, sans-serif;
       font-size: 16px; line-height: 1.4; color: #1a1a1a; margin: 24px auto; max-width: 1140px;
       padding: 0 16px; }
h1 { font-size: 26px; margin-bottom: 4px; }
h2 { font-size: 20px; margin-top: 32px; border-bottom: 1px solid #ccc; }
.banner { background: #c62828; color: #fff; font-weight: bold; font-size: 18px;
          padding: 12px 16px; border-radius: 4px; margin: 12px 0; white-space: pre-wrap; }
.status-ok { color: #1b5e20; font-weight: bold; }
.status-bad { color: #b71c1c; font-weight: bold; }
table { border-collapse: collapse; margin: 8px 0 12px 0; font-size: 15px; }
th, td { border: 1px solid #bbb; padding: 4px 10px; text-align: left; }
th { background: #eee; }
td.num { text-align: right; font-variant-numeric: tabular-nums; }
td.pass { background: #c8e6c9; color: #1b5e20; font-weight: bold; }
td.fail { background: #ffcdd2; color: #b71c1c; font-weight: bold; }
p.note { color: #444; }
figure { margin: 16px 0 28px 0; }
figure img { max-width: 100%; height: auto; border: 1px solid #ddd; }
figcaption { font-weight: bold; margin-bottom: 6px; }
pre { background: #f5f5f5; padding: 10px; overflow-x: auto; font-size: 14px; }
ul.facts { padding-left: 20px; }
"""


def _html_table(header: list, rows: list, caption: str | None = None) -> str:
    out = ["<table>"] + ([f"<caption>{html.escape(caption)}</caption>"] if caption else [])
    out += ["<tr>" + "".join(f"<th>{html.escape(h)}</th>" for h in header) + "</tr>"]
    for row in rows:
        cells = []
        for cell in row:
            if cell in ("PASS", "FAIL"):
                cls = "pass" if cell == "PASS" else "fail"
            else:
                cls = "num" if _is_number(cell) else ""
            cells.append(f'<td class="{cls}">{html.escape(cell)}</td>' if cls
                         else f"<td>{html.escape(cell)}</td>")
        out.append("<tr>" + "".join(cells) + "</tr>")
    out.append("</table>")
    return "\n".join(out)


def _is_number(text: str) -> bool:
    try:
        float(text)
    except ValueError:
        return False
    return True


def html_report(audit: dict, df, run: dict, parameters: dict | None = None,
                comparisons: dict | None = None) -> str:
    """The content of ``report.html``: one file, figures inline, no external reference."""
    if comparisons is None:
        comparisons = paper_comparisons(audit, df, run, parameters)
    name = html.escape(_diagram_name(run))
    status = run.get("status", "ok")
    parts = ["<!DOCTYPE html>", '<html lang="en">', "<head>", '<meta charset="utf-8">',
             f"<title>Energy report: {name}</title>", f"<style>{_CSS}</style>", "</head>",
             "<body>", f"<h1>Energy report: {name}</h1>"]
    if _incomplete(run):
        parts.append(f'<div class="banner">run incomplete: '
                     f"{html.escape(run.get('error') or _incomplete(run))}</div>")
    parts.append(f'<p>Status: <span class="{"status-ok" if status == "ok" else "status-bad"}">'
                 f"{html.escape(status)}</span></p>")
    parts.append('<ul class="facts">' + "".join(f"<li>{html.escape(f)}</li>"
                                                for f in _run_facts(run)) + "</ul>")
    tables = _tables(audit)
    for key, title, note, empty in _SECTIONS:
        header, rows = tables[key]
        parts += [f"<h2>{html.escape(title)}</h2>", f'<p class="note">{html.escape(note)}</p>']
        parts.append(_html_table(header, rows) if rows
                     else f"<p>{html.escape(empty.replace('`', ''))}</p>")
    parts += _comparison_html(comparisons)
    parts.append("<h2>Figures</h2>")
    shown = figures(audit, df, run, parameters, comparisons)
    if not shown:
        parts.append("<p>No figures: fewer than two samples were recorded.</p>")
    for title, png in shown:
        parts.append(f"<figure><figcaption>{html.escape(title)}</figcaption>"
                     f'<img alt="{html.escape(title)}" src="data:image/png;base64,{png}">'
                     "</figure>")
    parts += ["<h2>Summary</h2>", f"<pre>{html.escape(summary_text(audit, run))}</pre>",
              "</body>", "</html>", ""]
    return "\n".join(parts)


# ============================================================================ files

def write_reports(directory: Path, audit: dict, df, run: dict,
                  parameters: dict | None = None) -> list[Path]:
    """Write ``report.md`` and ``report.html`` into ``directory``, each atomically.

    Parameters
    ----------
    directory : Path
        Created if needed.
    audit : dict
        :func:`cosim.energy.audit.audit` of the run (with ``"series"``; without,
        the series are recomputed from ``df`` and ``run["audit_spec"]``).
    df : pandas.DataFrame
        The recorded time series (``time`` [s] first).
    run : dict
        The content of ``run.json`` (:meth:`cosim.result.Result.run_info`).
    parameters : dict, optional
        ``{"rho": ...}``: the power scaling for the inflow panel and the static
        force prediction of a Lee & Li controller; without it rho is the
        controller's own parameter (from the diagram), else a group weight on the
        master's tip port.

    Returns
    -------
    list of Path
        ``[report.md, report.html]``.
    """
    directory = Path(directory)
    comparisons = paper_comparisons(audit, df, run, parameters)
    md = markdown_report(audit, run, df, parameters, comparisons)
    page = html_report(audit, df, run, parameters, comparisons)   # both before either is written
    paths = [directory / "report.md", directory / "report.html"]
    for path, text in zip(paths, (md, page)):
        with atomic_path(path) as tmp:
            tmp.write_text(text, encoding="utf-8")
    return paths
