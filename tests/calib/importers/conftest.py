"""Recordings in the UNC MagTrack and NDI Track formats, built from known poses.

Shared by the importers' tests and the ``arreg import`` command's tests
(``tests/app/commands/test_importers.py`` imports them from here).
"""
import numpy as np

from arreg.calib import rotations as rot
from arreg.calib.auxiliary import AuxiliaryTransforms
from arreg.calib.importers.ndi import PORT_FIELDS
from arreg.calib.transforms import Pose, pq_from_transform, transform_from_pq


def random_aux(rng):
    return AuxiliaryTransforms(Pose([0, 0, 0.3], rot.normalize(rng.normal(size=4)), "receiver", "tip"),
                               Pose(rng.uniform(-1, 1, 3), rot.normalize(rng.normal(size=4)), "base", "transmitter"))


def unc_session(rng, n=4, aux=None):
    """True receiver poses, the FOB readings of them, and Faro tip2base readings closing the loop."""
    aux = aux or random_aux(rng)
    true_pos = rng.uniform(-1, 1, (n, 3))
    true_q = rot.normalize(rng.normal(size=(n, 4)))
    fob_p = true_pos[:, None] + rng.normal(scale=0.002, size=(n, 11, 3))
    fob_q = np.broadcast_to(true_q[:, None], (n, 11, 4))
    receiver2transmitter = transform_from_pq(true_pos, true_q)
    tip2base = (np.linalg.inv(aux.base2transmitter.as_matrix()) @ receiver2transmitter
                @ np.linalg.inv(aux.receiver2tip.as_matrix()))
    faro_p, faro_q = pq_from_transform(np.repeat(tip2base[:, None], 3, axis=1))
    return aux, true_pos, true_q, (fob_p, fob_q, faro_p, faro_q, np.arange(n) * 0.5)


NDI_HEADER = "\t".join(["Tools"] + (["Port No."] + list(PORT_FIELDS)) * 2)


def _ndi_group(port, frame, q, t_mm, state="OK"):
    if state != "OK":
        return [str(port), str(frame), "1", state] + [""] * 8
    return [str(port), str(frame), "1", "OK", *(repr(float(v)) for v in q), *(repr(float(v)) for v in t_mm), "0.12"]


def ndi_tsv(tmp_path, rng, n=6, missing_row=None):
    q = rot.normalize(rng.normal(size=(n, 2, 4)))
    t = rng.uniform(-500, 500, (n, 2, 3))
    lines = [NDI_HEADER]
    for i in range(n):
        g2 = _ndi_group(2, i, q[i, 1], t[i, 1], "Missing" if i == missing_row else "OK")
        lines.append("\t".join(["2"] + _ndi_group(1, i, q[i, 0], t[i, 0]) + g2))
    path = tmp_path / "ndi.tsv"
    path.write_text("\n".join(lines) + "\n")
    return path, q, t
