#!/usr/bin/env bash
# Real-client interchange test (README "Interchange"): the demo camera's raw and white images and
# light field exported for PlenoptiCam 0.9.3 and plenpy 0.9.2, read by those tools from PyPI.
#   1. PlenoptiCam's own calibration of our white image: count and mean pitch of its micro-image
#      centres against ours, its central view against ours (NCC ≥ 0.98, linear, upright);
#   2. PlenoptiCam with our white.json (no calibration of its own): central view NCC ≥ 0.99;
#   3. plenpy reads our sub-aperture mosaic; its refocus at slope 0 against ours at S = 0 (NCC ≥ 0.99);
#   4. the HCI export of a depth-AOV render has its keys, one PNG per view and finite PFMs;
#   5. hex: PlenoptiCam's own calibration of a focused plenoptic camera's white image against our hex
#      white.json (pattern, ptc_mean, centres), and its hex resampler run with our white.json.
# Python venvs are cached in .interop/ (gitignored; PLENOSIM_INTEROP_DIR overrides), so only the
# first run installs. Prints one closing line with the numbers.
set -euo pipefail
cd "$(dirname "$0")/.."
ROOT=$(pwd)
CACHE=${PLENOSIM_INTEROP_DIR:-$ROOT/.interop}
WORK=$CACHE/run
PY=${PYTHON:-python3}
mkdir -p "$CACHE"
rm -rf "$WORK"
mkdir -p "$WORK"

log() { echo "interop: $*" >&2; }

# --- Python clients (cached) ---
PCAM=$CACHE/venv-plenopticam
if [ ! -f "$PCAM/.complete" ]; then
    log "installing PlenoptiCam 0.9.3 into $PCAM"
    rm -rf "$PCAM"
    "$PY" -m venv "$PCAM"
    # plenopticam pins pyinstaller==4.10, which does not install on Python 3.11: take it without
    # its dependencies, then the ones it needs at run time, in versions that work together.
    "$PCAM/bin/pip" install -q --disable-pip-version-check --no-deps plenopticam==0.9.3
    "$PCAM/bin/pip" install -q --disable-pip-version-check numpy==1.24.4 scipy==1.9.3 \
        colour-demosaicing==0.2.3 colour-science==0.4.3 colour color-matcher==0.4.0 \
        color-space-converter imageio==2.31.1 docutils Pillow==9.5.0 requests depthy certifi \
        scikit-image==0.20.0 tifffile==2022.4.8
    touch "$PCAM/.complete"
fi
PLENPY=$CACHE/venv-plenpy
if [ ! -f "$PLENPY/.complete" ]; then
    log "installing plenpy 0.9.2 into $PLENPY"
    rm -rf "$PLENPY"
    "$PY" -m venv "$PLENPY"
    # plenpy refocuses with scipy.interpolate.interp2d, removed in SciPy 1.14
    "$PLENPY/bin/pip" install -q --disable-pip-version-check plenpy==0.9.2 tifffile numpy==1.26.4 \
        scipy==1.13.1
    touch "$PLENPY/.complete"
fi

# --- plenosim side ---
# PLENOSIM_BIN: a plenosim binary to test instead of building target/debug/plenosim
BIN=${PLENOSIM_BIN:-}
if [ -z "$BIN" ]; then
    cargo build --locked --quiet --bin plenosim
    BIN=$ROOT/target/debug/plenosim
fi
DEMO=$WORK/demo
mkdir -p "$DEMO"
log "demo camera: raw and white images"
# the built-in demo writes $WORK/demo/
(cd "$WORK" && "$BIN" >"$WORK/demo.log" 2>&1) || { cat "$WORK/demo.log" >&2; exit 1; }
"$BIN" decode "$DEMO/raw.exr" --white "$DEMO/white.exr" -o "$WORK/lf.lf" >/dev/null
"$BIN" refocus "$WORK/lf.lf" --shift 0 -o "$WORK/refocus0.tiff" >/dev/null
"$BIN" export plenopticam "$DEMO/raw.exr" --white "$DEMO/white.exr" -o "$WORK/pcam" >/dev/null
"$BIN" export plenpy "$WORK/lf.lf" --camera "$DEMO/camera.toml" -o "$WORK/plenpy" >/dev/null
"$BIN" export lftoolbox "$WORK/lf.lf" -o "$WORK/eslf" >/dev/null

log "depth AOV render (1 spp), decode --depth, export hci"
"$BIN" render --camera "$DEMO/camera.toml" --scene "$DEMO/scene.toml" --spp 1 --quiet \
    --aov depth -o "$WORK/gt.exr"
"$BIN" decode "$WORK/gt.exr" --white "$DEMO/white.exr" --depth "$WORK/gt.depth.exr" \
    --camera "$DEMO/camera.toml" -o "$WORK/gt.lf" >/dev/null
"$BIN" export hci "$WORK/gt.lf" --camera "$DEMO/camera.toml" -o "$WORK/hci" >/dev/null

log "hex lattice: focused plenoptic camera, white image, export plenopticam --camera"
"$BIN" camera design --kind fpc-keplerian --lens lenses/zeiss-batis-85mm-f1.8.toml --f-number 2.8 \
    --depth-range-mm 400:1000 --sensor paper-small --microlenses 15 -o "$WORK/fpc.toml" >/dev/null
# 16 spp: at 4 the sampling noise of the micro-images (smaller since the thick microlens's aperture
# is its front cell) makes PlenoptiCam's blob detector take a 7.6 px noise scale for the pitch.
"$BIN" render --camera "$WORK/fpc.toml" --white --spp 16 --quiet -o "$WORK/fpc-white.exr"
"$BIN" export plenopticam "$WORK/fpc-white.exr" --white "$WORK/fpc-white.exr" \
    --camera "$WORK/fpc.toml" -o "$WORK/pcam-hex" >/dev/null

# --- the clients ---
log "PlenoptiCam: own calibration and our white.json"
"$PCAM/bin/python" scripts/interop/pcam_check.py "$WORK/pcam" "$WORK/plenpy/lf.sai.tiff" \
    "$WORK/plenpy/lf.sai.json" "$WORK/pcam.json"
log "PlenoptiCam: hex calibration and resampling with our white.json"
"$PCAM/bin/python" scripts/interop/pcam_hex_check.py "$WORK/pcam-hex" "$WORK/pcam-hex.json" \
    >"$WORK/pcam-hex.log" 2>&1 || { cat "$WORK/pcam-hex.log" >&2; exit 1; }
log "plenpy: mosaic and refocus at slope 0"
"$PLENPY/bin/python" scripts/interop/plenpy_check.py "$WORK/plenpy" "$WORK/refocus0.tiff" \
    "$WORK/plenpy.json" >"$WORK/plenpy.log" 2>&1 || { cat "$WORK/plenpy.log" >&2; exit 1; }
"$PLENPY/bin/python" scripts/interop/hci_check.py "$WORK/hci" "$WORK/hci.json"

# --- verdict ---
"$PLENPY/bin/python" - "$WORK" <<'PYEOF'
import json, sys
w = sys.argv[1]
p = json.load(open(f"{w}/pcam.json"))
q = json.load(open(f"{w}/plenpy.json"))
h = json.load(open(f"{w}/hci.json"))
x = json.load(open(f"{w}/pcam-hex.json"))
checks = [
    ("PlenoptiCam own calibration: centre count within 2 % of ours",
     abs(p["own_count"] - p["our_count"]) <= 0.02 * p["our_count"]),
    ("PlenoptiCam own calibration: mean pitch within 0.05 px of ours",
     abs(p["own_pitch_px"] - p["our_pitch_px"]) <= 0.05),
    ("PlenoptiCam own calibration: central view NCC >= 0.98", p["own_ncc"] >= 0.98),
    ("PlenoptiCam with our white.json: central view NCC >= 0.99", p["json_ncc"] >= 0.99),
    # our centres are exact: at least as good as PlenoptiCam's own estimate (a half-pixel error in
    # the centres still gives 0.992 on the demo, but falls below its own 0.99998)
    ("PlenoptiCam with our white.json does at least as well as with its own calibration",
     p["json_ncc"] >= p["own_ncc"]),
    ("plenpy refocus at slope 0 vs ours at S = 0: NCC >= 0.99", q["refocus_ncc"] >= 0.99),
    ("HCI export: keys, one PNG per view, PFMs of the view size with varying finite values", h["ok"]),
    ("hex: PlenoptiCam's own calibration of our white image finds a hex pattern and our lens grid",
     x["own_pat_type"] == "hex" and x["own_lenses"] == x["our_lenses"]),
    ("hex: its lattice pitch within 1 % of ours, our row spacing = pitch*sqrt(3)/2 = ptc_mean[0]",
     abs(x["own_pitch_px"] - x["our_pitch_px"]) <= 0.01 * x["our_pitch_px"]
     and abs(x["our_row_px"] - x["our_ptc_mean"][0]) < 1e-6
     and abs(x["our_ptc_mean"][0] / x["our_ptc_mean"][1] - 3 ** 0.5 / 2) < 1e-9),
    # ours are the chief-ray MICs, which sit slightly outward of the white micro-images' centroids
    # off axis (0.32 px rms here; PlenoptiCam calibrates to centroids: 0.25 px); a 1 px error gives 1.05
    ("hex: our centres within 0.5 px rms of the white image's micro-image centroids",
     x["our_centroid_rms_px"] <= 0.5),
    ("hex: its hex resampler runs on our white.json (finite output)", x["aligned_finite"]),
]
failed = [name for name, ok in checks if not ok]
for name in failed:
    print(f"FAILED: {name}")
print(f"interop: PlenoptiCam own calibration {p['own_count']} centres ({p['own_lenses'][0]}x{p['own_lenses'][1]}) "
      f"pitch {p['own_pitch_px']:.4f} px vs ours {p['our_count']} ({p['our_lenses'][0]}x{p['our_lenses'][1]}) "
      f"{p['our_pitch_px']:.4f} px, central view NCC {p['own_ncc']:.6f}; with our white.json NCC {p['json_ncc']:.6f}; "
      f"plenpy refocus NCC {q['refocus_ncc']:.6f}; HCI {h['views']} views, disparity {h['disp_min']:.3f}..{h['disp_max']:.3f} px; "
      f"hex {x['our_count']} centres ({x['our_lenses'][0]}x{x['our_lenses'][1]}) pitch {x['our_pitch_px']:.4f} px, "
      f"its own {x['own_count']} {x['own_pat_type']} ({x['own_lenses'][0]}x{x['own_lenses'][1]}) pitch {x['own_pitch_px']:.4f} px; "
      f"centroid rms ours {x['our_centroid_rms_px']:.3f} px, its own {x['own_centroid_rms_px']:.3f} px")
print(f"{len(checks) - len(failed)} passed, {len(failed)} failed")
sys.exit(1 if failed else 0)
PYEOF
