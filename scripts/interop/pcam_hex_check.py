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

from plenopticam.cfg import PlenopticamConfig
from plenopticam.misc import PlenopticamStatus
from plenopticam.lfp_calibrator import LfpCalibrator
from plenopticam.lfp_aligner import LfpAligner


def main():
    export_dir, out_json = sys.argv[1:3]
    white = tifffile.imread(os.path.join(export_dir, "white.tiff")).astype(np.float64)
    with open(os.path.join(export_dir, "white.json")) as f:
        ours = json.load(f)
    our = np.asarray(ours["mic_list"], dtype=np.float64)
    work = tempfile.mkdtemp(prefix="pcam-hex-")
    sta = PlenopticamStatus()

    def config():
        cfg = PlenopticamConfig()
        cfg.default_values()
        cfg.params[cfg.opt_prnt] = False
        cfg.params[cfg.opt_dbug] = False
        cfg.params[cfg.lfp_path] = os.path.join(work, "raw.tiff")
        cfg.params[cfg.cal_path] = os.path.join(work, "white.tiff")
        cfg.params[cfg.cal_meta] = os.path.join(work, "white.json")
        cfg.params[cfg.ptc_leng] = 7
        return cfg

    # 1. its own calibration of our white image
    cfg = config()
    LfpCalibrator(white.copy(), cfg, sta).main()
    mics = np.asarray(cfg.calibs[cfg.mic_list], dtype=np.float64)
    own_pat = cfg.calibs.get(cfg.pat_type)
    own_ptc = [float(v) for v in np.ravel(cfg.calibs[cfg.ptc_mean])]
    # distance from each of our centres to its nearest centre of PlenoptiCam's
    d = np.sqrt(((our[:, None, :2] - mics[None, :, :2]) ** 2).sum(axis=-1)).min(axis=1)

    # 2. its hex resampler with our white.json
    cfg = config()
    cfg.calibs = {k: ours[k] for k in ("pat_type", "ptc_mean", "mic_list")}
    al = LfpAligner(white.copy(), cfg=cfg, sta=sta, wht_img=white.copy())
    al.main()
    aligned = np.asarray(al.lfp_img)
    rows, cols = int(our[:, 2].max()) + 1, int(our[:, 3].max()) + 1
    json.dump({
        "our_pat_type": ours["pat_type"], "our_ptc_mean": ours["ptc_mean"],
        "our_count": int(len(our)), "our_lenses": [rows, cols],
        "own_pat_type": own_pat, "own_ptc_mean": own_ptc, "own_count": int(len(mics)),
        "centre_dist_median_px": float(np.median(d)), "centre_dist_p90_px": float(np.percentile(d, 90)),
        "aligned_shape": list(aligned.shape), "aligned_finite": bool(np.isfinite(aligned).all()),
        "aligned_rows_per_lens": aligned.shape[0] / rows,
    }, open(out_json, "w"), indent=1)


if __name__ == "__main__":
    main()
