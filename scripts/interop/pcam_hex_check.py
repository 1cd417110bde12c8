"""PlenoptiCam 0.9.3 on a hexagonal `export plenopticam --camera` (focused plenoptic camera):
its own calibration of our white image against our hex white.json (pattern, count, pitch, centre
distance), then its hex resampler (LfpAligner) run with our white.json.

Usage: python pcam_hex_check.py EXPORT_DIR OUT_JSON
"""
import json
import os
import sys
import tempfile

import numpy as np
import tifffile

from plenopticam.misc import PlenopticamStatus
from plenopticam.lfp_calibrator import LfpCalibrator
from plenopticam.lfp_aligner import LfpAligner

from pcam_common import pcam_config


def lattice(mics):
    """(mean x step within lens rows, mean spacing of the lens rows' mean y) of a [y, x, ly, lx] list."""
    m = np.asarray(mics, dtype=np.float64)
    dx, ys = [], []
    for ly in np.unique(m[:, 2]):
        r = m[m[:, 2] == ly]
        r = r[np.argsort(r[:, 3])]
        dx.extend(np.diff(r[:, 1]).tolist())
        ys.append(r[:, 0].mean())
    return float(np.mean(dx)), float(np.mean(np.diff(ys)))


def centroid_rms(white, mics, pitch, iterations=20):
    """RMS distance (px) of the listed centres from the white image's micro-image centroids, over
    the lenses off the list's border (the independent reference): the intensity centroid in a
    disc of radius pitch/2, re-centred on itself until it settles (a window that stayed on the
    guess would be biased toward it inside a flat micro-image)."""
    w = white.mean(axis=-1) if white.ndim == 3 else white
    m = np.asarray(mics, dtype=np.float64)
    rows, cols = m[:, 2].max(), m[:, 3].max()
    yy, xx = np.mgrid[0:w.shape[0], 0:w.shape[1]]
    r2 = (0.5 * pitch) ** 2
    d2 = []
    for y, x, ly, lx in m:
        if ly in (0, rows) or lx in (0, cols):
            continue
        cy, cx = y, x
        for _ in range(iterations):
            sel = (yy - cy) ** 2 + (xx - cx) ** 2 <= r2
            s = w[sel].sum()
            cy, cx = (w[sel] * yy[sel]).sum() / s, (w[sel] * xx[sel]).sum() / s
        d2.append((cy - y) ** 2 + (cx - x) ** 2)
    return float(np.sqrt(np.mean(d2)))


def main():
    export_dir, out_json = sys.argv[1:3]
    white = tifffile.imread(os.path.join(export_dir, "white.tiff")).astype(np.float64)
    with open(os.path.join(export_dir, "white.json")) as f:
        ours = json.load(f)
    our = np.asarray(ours["mic_list"], dtype=np.float64)
    work = tempfile.mkdtemp(prefix="pcam-hex-")
    sta = PlenopticamStatus()

    # 1. its own calibration of our white image
    cfg = pcam_config(work)
    LfpCalibrator(white.copy(), cfg, sta).main()
    mics = np.asarray(cfg.calibs[cfg.mic_list], dtype=np.float64)
    own_pat = cfg.calibs.get(cfg.pat_type)
    own_px, own_row = lattice(mics)
    our_px, our_row = lattice(our)

    # 2. its hex resampler with our white.json (no calibration of its own)
    cfg = pcam_config(work)
    cfg.calibs = {k: ours[k] for k in ("pat_type", "ptc_mean", "mic_list")}
    al = LfpAligner(white.copy(), cfg=cfg, sta=sta, wht_img=white.copy())
    al.main()
    aligned = np.asarray(al.lfp_img)
    rows, cols = int(our[:, 2].max()) + 1, int(our[:, 3].max()) + 1
    json.dump({
        "our_pat_type": ours["pat_type"], "our_ptc_mean": ours["ptc_mean"],
        "our_count": int(len(our)), "our_lenses": [rows, cols],
        "our_pitch_px": our_px, "our_row_px": our_row,
        "own_pat_type": own_pat, "own_count": int(len(mics)),
        "own_lenses": [int(mics[:, 2].max()) + 1, int(mics[:, 3].max()) + 1],
        "own_pitch_px": own_px, "own_row_px": own_row,
        "our_centroid_rms_px": centroid_rms(white, our, our_px),
        "own_centroid_rms_px": centroid_rms(white, mics, own_px),
        "aligned_shape": list(aligned.shape), "aligned_finite": bool(np.isfinite(aligned).all()),
    }, open(out_json, "w"), indent=1)


if __name__ == "__main__":
    main()
