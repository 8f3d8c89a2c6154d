"""Importers from other tools' recordings to the interchange :class:`~arreg.calib.readings_csv.Readings`.

* :mod:`arreg.calib.importers.unc`: the UNC MagTrack binary (11 FOB + 3 Faro readings per sample);
* :mod:`arreg.calib.importers.ndi`: NDI Track TSV exports (one column group per tool port);
* :mod:`arreg.calib.importers.auxiliary_json`: the auxiliary transforms that close the loop.
"""
from arreg.calib.importers.auxiliary_json import load_auxiliary, save_auxiliary
from arreg.calib.importers.ndi import read_ndi_tsv
from arreg.calib.importers.unc import read_unc, write_unc

__all__ = ["load_auxiliary", "save_auxiliary", "read_ndi_tsv", "read_unc", "write_unc"]
