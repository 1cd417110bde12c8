"""Checks an HCI-layout export the way the benchmark's file_io.py reads it: parameters.cfg keys,
one input_CamNNN.png per view, and the PFMs (bottom-up rows, negative scale = little-endian).

Usage: python hci_check.py HCI_DIR OUT_JSON
"""
import configparser
import json
import os
import sys

import numpy as np

KEYS = {
    "intrinsics": ["image_resolution_x_px", "image_resolution_y_px", "focal_length_mm",
                   "sensor_size_mm", "fstop"],
    "extrinsics": ["num_cams_x", "num_cams_y", "baseline_mm", "focus_distance_m",
                   "center_cam_x_m", "center_cam_y_m", "center_cam_z_m", "center_cam_rx_rad",
                   "center_cam_ry_rad", "center_cam_rz_rad"],
    "meta": ["disp_min", "disp_max", "frustum_disp_min", "frustum_disp_max", "depth_map_scale",
             "scene", "category", "date", "version", "authors", "contact"],
}


def read_pfm(path):
    with open(path, "rb") as f:
        assert f.readline().rstrip() == b"Pf"
        w, h = (int(v) for v in f.readline().split())
        scale = float(f.readline())
        data = np.fromfile(f, "<f" if scale < 0 else ">f").reshape(h, w)
    return np.flipud(data) * abs(scale)


def main():
    d, out = sys.argv[1:3]
    cfg = configparser.ConfigParser()
    cfg.read(os.path.join(d, "parameters.cfg"))
    missing = [f"{s}.{k}" for s, ks in KEYS.items() for k in ks if not cfg.has_option(s, k)]
    w = cfg.getint("intrinsics", "image_resolution_x_px")
    h = cfg.getint("intrinsics", "image_resolution_y_px")
    n = cfg.getint("extrinsics", "num_cams_x") * cfg.getint("extrinsics", "num_cams_y")
    views = [f for f in os.listdir(d) if f.startswith("input_Cam") and f.endswith(".png")]
    want = {f"input_Cam{i:03d}.png" for i in range(n)}
    disp = read_pfm(os.path.join(d, "gt_disp_lowres.pfm"))
    depth = read_pfm(os.path.join(d, "gt_depth_lowres.pfm"))
    ok_disp = disp.shape == (h, w) and np.isfinite(disp).all() and np.ptp(disp) > 0
    finite_depth = depth[np.isfinite(depth)]
    # depth in metres, finite everywhere (background at a finite far value)
    ok_depth = depth.shape == (h, w) and finite_depth.size == depth.size and np.ptp(finite_depth) > 0
    ok = not missing and set(views) == want and ok_disp and ok_depth
    json.dump({"ok": bool(ok), "missing_keys": missing, "views": len(views), "want_views": n,
               "disp_min": float(disp.min()), "disp_max": float(disp.max()),
               "depth_finite_fraction": float(finite_depth.size / depth.size),
               "depth_min_m": float(finite_depth.min()) if finite_depth.size else None,
               "depth_max_m": float(finite_depth.max()) if finite_depth.size else None},
              open(out, "w"), indent=1)


if __name__ == "__main__":
    main()
