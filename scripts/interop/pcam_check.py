"""PlenoptiCam 0.9.3 on plenosim's `export plenopticam` files: its own calibration against ours,
and its central view (with its calibration, then with our white.json) against ours.

Usage: python pcam_check.py EXPORT_DIR OURS_TIFF OURS_JSON OUT_JSON
  EXPORT_DIR  output of `plenosim export plenopticam` (raw.tiff, white.tiff, white.json)
  OURS_TIFF   plenosim's upright sub-aperture mosaic (float32, `export plenpy`), OURS_JSON its sidecar
Prints nothing on success but writes the numbers to OUT_JSON.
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
from plenopticam.lfp_extractor.lfp_cropper import LfpCropper
from plenopticam.lfp_extractor.lfp_rearranger import LfpRearranger

from pcam_common import pcam_config


def ncc(a, b):
    a = a - a.mean()
    b = b - b.mean()
    return float((a * b).sum() / np.sqrt((a * a).sum() * (b * b).sum()))


def best_ncc(theirs, ours, reach=3):
    """NCC of `theirs` (PlenoptiCam's central view, raw orientation) rotated upright, against
    `ours`, over integer lens offsets up to `reach` (its lens grid may start a lens earlier)."""
    t = np.rot90(theirs, 2)
    best = (-2.0, (0, 0))
    for dy in range(-reach, reach + 1):
        for dx in range(-reach, reach + 1):
            h = min(t.shape[0], ours.shape[0]) - 2 * reach
            w = min(t.shape[1], ours.shape[1]) - 2 * reach
            ta = t[reach + dy:reach + dy + h, reach + dx:reach + dx + w]
            oa = ours[reach:reach + h, reach:reach + w]
            if ta.shape != oa.shape or ta.size == 0:
                continue
            v = ncc(ta, oa)
            if v > best[0]:
                best = (v, (dy, dx))
    return best


def lattice_pitch(mics):
    """Mean spacing (px) of neighbouring centres of a [y, x, ly, lx] list: x steps within lens
    rows and y steps within lens columns."""
    m = np.asarray(mics, dtype=np.float64)
    steps = []
    for axis, other, coord in ((3, 2, 1), (2, 3, 0)):
        for k in np.unique(m[:, other]):
            line = m[m[:, other] == k]
            line = line[np.argsort(line[:, axis])]
            d = np.diff(line[:, axis])
            steps.extend((np.diff(line[:, coord])[d == 1]).tolist())
    return float(np.mean(steps))


def mono(img):
    img = np.asarray(img, dtype=np.float64)
    return img.mean(axis=-1) if img.ndim == 3 else img


def central_view(raw, white, cfg, sta):
    obj = LfpAligner(raw.copy(), cfg=cfg, sta=sta, wht_img=white.copy())
    obj.main()
    crop = LfpCropper(lfp_img_align=obj.lfp_img, cfg=cfg, sta=sta)
    crop.main()
    arr = LfpRearranger(crop.lfp_img_align, cfg=cfg, sta=sta)
    arr.main()
    vp = arr.vp_img_arr
    c = vp.shape[0] // 2
    return mono(vp[c, c])


def main():
    export_dir, ours_tiff, ours_json, out_json = sys.argv[1:5]
    raw = tifffile.imread(os.path.join(export_dir, "raw.tiff")).astype(np.float64)
    white = tifffile.imread(os.path.join(export_dir, "white.tiff")).astype(np.float64)
    with open(os.path.join(export_dir, "white.json")) as f:
        our_cal = json.load(f)
    meta = json.load(open(ours_json))
    mosaic = mono(tifffile.imread(ours_tiff))
    nj, ni, nl, nk = meta["s_max"], meta["t_max"], meta["u_max"], meta["v_max"]
    ours = mosaic[(nl // 2) * nj:(nl // 2 + 1) * nj, (nk // 2) * ni:(nk // 2 + 1) * ni]

    work = tempfile.mkdtemp(prefix="pcam-")
    sta = PlenopticamStatus()

    # 1. PlenoptiCam's own calibration
    cfg = pcam_config(work)
    cal = LfpCalibrator(white.copy(), cfg, sta)
    cal.main()
    mics = np.asarray(cfg.calibs[cfg.mic_list])
    own_count = int(len(mics))
    own_lenses = [int(mics[:, 2].max()) + 1, int(mics[:, 3].max()) + 1]
    own_pitch = lattice_pitch(mics)
    own_ptc_mean = [float(v) for v in np.ravel(cfg.calibs[cfg.ptc_mean])]
    own_view = central_view(raw, white, cfg, sta)
    own_ncc, own_off = best_ncc(own_view, ours)

    # 2. our white.json
    cfg = pcam_config(work)
    cfg.calibs = {k: our_cal[k] for k in ("pat_type", "ptc_mean", "mic_list")}
    our_view = central_view(raw, white, cfg, sta)
    json_ncc, json_off = best_ncc(our_view, ours)

    ours_mics = np.asarray(our_cal["mic_list"])
    result = {
        "own_count": own_count,
        "own_lenses": own_lenses,
        "own_pitch_px": own_pitch,
        "our_count": int(len(ours_mics)),
        "our_lenses": [int(ours_mics[:, 2].max()) + 1, int(ours_mics[:, 3].max()) + 1],
        "our_pitch_px": lattice_pitch(ours_mics),
        "own_ptc_mean": own_ptc_mean,
        "our_ptc_mean": our_cal["ptc_mean"],
        "own_ncc": own_ncc,
        "own_offset": own_off,
        "json_ncc": json_ncc,
        "json_offset": json_off,
        "view_shapes": [list(own_view.shape), list(our_view.shape), list(ours.shape)],
    }
    with open(out_json, "w") as f:
        json.dump(result, f, indent=1)


if __name__ == "__main__":
    main()
