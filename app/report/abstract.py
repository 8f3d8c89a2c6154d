"""The report's abstract: the run's key results beside the paper's in a few sentences, with
when, on what machine and under what load the run was made."""
from __future__ import annotations

from arreg.app.report import html as h
from arreg.app.report.metrics import get
from arreg.app.report.paper import PAPER


def run_context(config: dict | None, prov: dict, metrics: dict, generated: str) -> dict:
    """``{"date", "cpu", "cores", "load", "load_when"}``: from the run's ``demo.json`` when it has
    them (the demo records its start and machine), else the machine writing the report."""
    config = config or {}
    run_machine = config.get("machine") or {}
    here = prov.get("machine") or {}
    throughput = get(metrics, "pipeline.throughput.lut+vision.load") or {}
    if throughput.get("load_1min") is not None:
        load, when = throughput["load_1min"], "during the throughput measurement"
    elif run_machine.get("load_at_start"):
        load, when = run_machine["load_at_start"][0], "when the run started"
    else:
        load, when = here.get("load_now"), "when the report was written"
    return {"date": config.get("started_utc") or generated,
            "cpu": run_machine.get("cpu") or here.get("cpu") or "an unrecorded CPU",
            "cores": run_machine.get("cores") or here.get("cores"), "load": load, "load_when": when}


def _mean(metrics: dict, key: str):
    return get(metrics, f"calibration.{key}")


def _sentences(metrics: dict, ctx: dict, lab: str | None) -> list[str]:
    out = []
    cores = f", {ctx['cores']} cores" if ctx["cores"] else ""
    load = ""
    if isinstance(ctx["load"], (int, float)):
        load = f"; 1-minute load {ctx['load']:.2f} {ctx['load_when']}"
        if ctx["cores"] and ctx["load"] > ctx["cores"]:
            load += " (a busy machine: other jobs held cores)"
    samples = get(metrics, "collection.samples")
    out.append(f"This run was made on {ctx['date']} on {ctx['cpu']}{cores}{load}"
               + (f", in the simulated {lab}" if lab else "")
               + (f" from {samples} calibration samples (the paper's table: {PAPER['collection']['samples']})"
                  if samples else "") + ".")
    r = get(metrics, "calibration.reduction_percent")
    if isinstance(r, dict):
        p = PAPER["independent"]
        out.append(f"On independent test sets the paper's correction table removed {r['position']:.1f} % of the mean "
                   f"position error ({_mean(metrics, 'position_mm.before.mean'):.1f} to "
                   f"{_mean(metrics, 'position_mm.after.mean'):.1f} mm) and {r['orientation']:.1f} % of the "
                   f"orientation error ({_mean(metrics, 'orientation_deg.before.mean'):.2f} to "
                   f"{_mean(metrics, 'orientation_deg.after.mean'):.2f} deg); the paper removed "
                   f"{p['reduction_percent']['position']} % ({p['position_mm']['before']['mean']} to "
                   f"{p['position_mm']['after']['mean']} mm) and {p['reduction_percent']['orientation']} % "
                   f"({p['orientation_deg']['before']['mean']} to {p['orientation_deg']['after']['mean']} deg).")
    better = get(metrics, "outdoors.corrected_lab_better_than_outdoors")
    outdoors = get(metrics, "outdoors.position_mm.before.mean")
    if better is not None and outdoors is not None and isinstance(r, dict):
        out.append(f"Corrected readings in the lab were {'more' if better else 'less'} accurate than uncorrected ones "
                   f"outdoors ({_mean(metrics, 'position_mm.after.mean'):.1f} against {outdoors:.1f} mm; the paper: "
                   f"more, {PAPER['independent']['position_mm']['after']['mean']} against "
                   f"{PAPER['outdoors']['position_mm']['before']['mean']} mm).")
    reg = metrics.get("registration") or {}
    medians = {v: get(reg, f"{v}.pixels.median") for v in ("raw", "lut", "lut+vision")}
    if all(isinstance(v, (int, float)) for v in medians.values()):
        out.append(f"In the see-through pipeline the median misregistration was {medians['raw']:.1f} px with the "
                   f"tracker as measured, {medians['lut']:.1f} px with the table and {medians['lut+vision']:.2f} px "
                   "with the table and landmarks (pooled over every measured feature), the order of the paper's "
                   "Figure 2.")
    targets = metrics.get("targets") or {}
    if targets:
        short = [k for k, t in targets.items() if t.get("met") is False]
        unjudged = [k for k, t in targets.items() if t.get("met") is None]
        met = sum(1 for t in targets.values() if t.get("met"))
        text = f"{met} of {len(targets)} targets are met"
        if short:
            text += f"; not met: {', '.join(target_name(k) for k in short)}"
        if unjudged:
            text += f"; not judged (machine busy): {', '.join(target_name(k) for k in unjudged)}"
        out.append(text + " (the Targets table).")
    return out


def target_name(key: str) -> str:
    """A target's short name for running text: its description up to the first comma or bracket."""
    from arreg.app.report.targets import MEASURES

    text = MEASURES.get(key, key.replace("_", " "))
    for stop in (" (", ": "):
        text = text.split(stop, 1)[0]
    return text


def abstract(metrics: dict, config: dict | None, prov: dict, generated: str) -> str:
    """The abstract as HTML (a box under the title)."""
    lab = get(config or {}, "config.lab")
    sentences = _sentences(metrics, run_context(config, prov, metrics, generated), lab)
    return f'<div class="abstract"><h2>Abstract</h2><p>{h.esc(" ".join(sentences))}</p></div>'
