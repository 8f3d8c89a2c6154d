"""The report's provenance section: software versions, the run's settings, input hashes."""
from __future__ import annotations

import json

from arreg.app.report import html as h


def provenance_section(prov: dict) -> str:
    parts = ["<h3>Software</h3>", h.table(["package", "version"], [[k, v] for k, v in prov["versions"].items()])]
    parts.append("<h3>Configuration and seeds</h3>")
    parts.append(h.preformatted(json.dumps(prov["config"], indent=2)) if prov["config"]
                 else h.missing("no demo.json (the run's settings)"))
    parts.append("<h3>Input files</h3>")
    parts.append(h.table(["file", "bytes", "sha256"], [[f["path"], f["bytes"], f["sha256"]] for f in prov["inputs"]]))
    return "".join(parts)
