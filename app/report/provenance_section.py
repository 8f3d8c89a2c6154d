"""The report's provenance section: the machine, software versions, the run's settings as
tables (not its raw JSON), each step's time, and the input files' hashes."""
from __future__ import annotations

from arreg.app.report import html as h
from arreg.app.report.json_table import flatten, human_key


def _pairs(d: dict, digits: int = 2) -> str:
    return h.table(["", "value"], [[human_key(k), v] for k, v in flatten(d)], digits=digits, text_columns=(1,))


def run_part(config: dict) -> str:
    """demo.json: when and where, the settings, the seeds, the step times and the notes."""
    parts = []
    machine = config.get("machine") or {}
    if config.get("started_utc") or machine:
        load = machine.get("load_at_start") or []
        parts.append(h.table(["run", ""], [["started", config.get("started_utc")], ["CPU", machine.get("cpu")],
                                           ["cores", machine.get("cores")], ["platform", machine.get("platform")],
                                           ["load average at the start (1, 5, 15 min)", load]],
                             text_columns=(1,)))
    if isinstance(config.get("config"), dict):
        parts.append("<h4>Settings</h4>" + _pairs(config["config"]))
    if isinstance(config.get("seeds"), dict):
        parts.append("<h4>Seeds (each step's, derived from the run's seed)</h4>"
                     + h.table(["step", "seed"], [[k, v] for k, v in config["seeds"].items()]))
    if isinstance(config.get("times_s"), dict):
        parts.append("<h4>Wall time per step</h4>"
                     + h.table(["step", "seconds"], [[k, v] for k, v in config["times_s"].items()], digits=1))
    for name, why in (config.get("notes") or {}).items():
        parts.append(h.note(f"Note ({name}): {why}."))
    known = {"machine", "started_utc", "config", "seeds", "times_s", "notes"}
    rest = {k: v for k, v in config.items() if k not in known}
    if rest:
        parts.append(_pairs(rest))
    return "".join(parts)


def provenance_section(prov: dict) -> str:
    parts = []
    here = prov.get("machine")
    if here:
        parts.append(h.note(f"Report written on {here.get('cpu') or 'an unrecorded CPU'} ({here.get('cores')} cores, "
                            f"{here.get('platform')})."))
    parts += ["<h3>Software</h3>", h.table(["package", "version"], [[k, v] for k, v in prov["versions"].items()],
                                           text_columns=(1,))]
    parts.append("<h3>Configuration and seeds</h3>")
    parts.append(run_part(prov["config"]) if prov["config"] else h.missing("no demo.json (the run's settings)"))
    parts.append("<h3>Input files</h3>")
    parts.append(h.table(["file", "bytes", "sha256"],
                         [[f["path"], f["bytes"], h.Raw(f"<code>{h.esc(f['sha256'])}</code>")] for f in prov["inputs"]],
                         text_columns=(2,)))
    return "".join(parts)
