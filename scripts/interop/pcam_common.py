"""What the PlenoptiCam checks share: a PlenoptiCam 0.9.3 configuration for a work folder."""
import os

from plenopticam.cfg import PlenopticamConfig


def pcam_config(work, ptc_leng=7):
    """PlenoptiCam's defaults, quiet, with raw.tiff / white.tiff / white.json in `work` and a
    micro-image patch of `ptc_leng` px (its -p; 9 crashed with a 129×130 broadcast error on the
    demo's 1161² image, 7 does not)."""
    cfg = PlenopticamConfig()
    cfg.default_values()
    cfg.params[cfg.opt_prnt] = False
    cfg.params[cfg.opt_dbug] = False
    cfg.params[cfg.lfp_path] = os.path.join(work, "raw.tiff")
    cfg.params[cfg.cal_path] = os.path.join(work, "white.tiff")
    cfg.params[cfg.cal_meta] = os.path.join(work, "white.json")
    cfg.params[cfg.ptc_leng] = ptc_leng
    return cfg
