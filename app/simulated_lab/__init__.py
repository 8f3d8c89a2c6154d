"""What ``arreg sim`` runs on the simulated lab: its error survey beside the paper's numbers,
and a collection session written straight to an interchange CSV (no device protocol; the
crash-safe collection through the FOB protocol is :mod:`arreg.app.collection`)."""
