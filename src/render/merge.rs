//! Joining the shards of a render ([`super::shard`]) into the file the render in one piece writes.
//!
//! [`merge`] reads every shard's sidecar and refuses, naming the files and the reason: a set with
//! a shard missing or given twice, shards of different shard counts, tile sizes or assignments,
//! and shards of different inputs (the SHA-256 inputs hash every job and checkpoint carries, which
//! covers camera, lens, scene and housing files, white, dispersion, precision, spp and seed). Then
//! it joins the shards' EXRs block by block ([`super::exr_blocks`]): every layer and channel (the
//! RGB `raw` layer and any other, e.g. AOVs, whatever the sample type); a block that one shard
//! owns whole is copied as its compressed bytes, a block shared by several shards is decoded from
//! each, joined and encoded again, by the same routine as a render's writer. So the bytes equal
//! the one-piece render's, and with the shard assignment of [`super::shard`] almost nothing is
//! decoded or encoded. The PNG preview is made from the joined RGB layer, decoded block by block,
//! by the same encoder as a render's, so it is identical too ([`merge_with`] can leave it out: it is most of the merge's
//! time). The AOV files of the shards (`OUT.shard-K-of-N.<aov>.exr`, named in the sidecars' `aovs`)
//! are joined the same way into `OUT.<aov>.exr`, written before the radiance EXR.
//!
//! **Sidecar.** The merged `OUT.exr.json` is the shards' common metadata (identical in every
//! shard but for `render_seconds` and `shard`) without `shard`, with `render_seconds` the sum over
//! the shards (the CPU-side wall time spent) and one key added, `merged_shards: N`. Everything else
//! (camera, lens, files, spp, seed, inputs hash, size, first-order data) equals the one-piece
//! sidecar's.
use std::path::{Path, PathBuf};
use std::time::Instant;

use super::exr_blocks::{self, Joined};
use super::output::{sidecar_path, write_atomic, write_atomic_with};
use super::shard::{tiles_per_row, Shard, ASSIGNMENT};
use super::{tiles, RenderError, Tile};

/// What [`merge`] wrote.
#[derive(Debug, Clone)]
pub struct MergeOutcome {
    /// The merged EXR (its PNG preview and sidecar are beside it).
    pub output: PathBuf,
    /// N.
    pub shards: u32,
    /// Image width (px).
    pub width: usize,
    /// Image height (px).
    pub height: usize,
    /// EXR layers merged (1 for a plain render).
    pub layers: usize,
    /// Sum of the shards' render times (s).
    pub render_seconds: f64,
    /// Wall time of the merge (s): reading, joining and writing.
    pub merge_seconds: f64,
    /// Of which: reading the shards and joining their blocks (s).
    pub join_seconds: f64,
    /// Of which: the PNG preview, decoding the RGB layer and encoding (s; 0 without it).
    pub png_seconds: f64,
    /// EXR blocks copied as compressed bytes (all files).
    pub blocks_copied: usize,
    /// EXR blocks shared by several shards: decoded, joined and encoded again (all files).
    pub blocks_recompressed: usize,
}

/// One shard's sidecar, checked.
struct ShardMeta {
    file: PathBuf,
    shard: Shard,
    tile_px: usize,
    inputs_hash: String,
    width: usize,
    height: usize,
    render_seconds: f64,
    /// The metadata without `shard` and `render_seconds` (must agree between shards).
    common: serde_json::Value,
}

fn refuse(reason: String) -> RenderError {
    RenderError::Merge { reason }
}

fn read_meta(file: &Path) -> Result<ShardMeta, RenderError> {
    let side = sidecar_path(file);
    let bad = |reason: String| RenderError::Decode {
        path: side.clone(),
        reason,
    };
    let text = std::fs::read(&side).map_err(|source| RenderError::Io {
        path: side.clone(),
        source,
    })?;
    let mut meta: serde_json::Value =
        serde_json::from_slice(&text).map_err(|e| bad(format!("not JSON: {e}")))?;
    let obj = meta
        .as_object_mut()
        .ok_or_else(|| bad("not a JSON object".into()))?;
    let shard = obj.remove("shard").ok_or_else(|| {
        bad("no `shard` object: not a shard of a render (render with --shard K/N)".into())
    })?;
    let uint = |v: &serde_json::Value, field: &str| -> Result<u64, RenderError> {
        v.get(field)
            .and_then(serde_json::Value::as_u64)
            .ok_or_else(|| bad(format!("field `{field}` missing or not a whole number")))
    };
    let index = uint(&shard, "index")?;
    let count = uint(&shard, "count")?;
    let tile_px = uint(&shard, "tile_px")? as usize;
    let assignment = shard.get("assignment").and_then(|a| a.as_str());
    if assignment != Some(ASSIGNMENT) {
        return Err(bad(format!(
            "shard.assignment {assignment:?} is not {ASSIGNMENT:?} (a shard of another plenosim version)"
        )));
    }
    let shard = Shard::new(
        u32::try_from(index).unwrap_or(0),
        u32::try_from(count).unwrap_or(0),
    )
    .map_err(|e| bad(format!("field `shard`: {e}")))?;
    let inputs_hash = obj
        .get("inputs_hash")
        .and_then(|h| h.as_str())
        .filter(|h| !h.is_empty())
        .ok_or_else(|| bad("field `inputs_hash` missing".into()))?
        .to_string();
    let common = serde_json::Value::Object(obj.clone());
    let width = uint(&common, "width_px")? as usize;
    let height = uint(&common, "height_px")? as usize;
    let render_seconds = obj
        .remove("render_seconds")
        .and_then(|v| v.as_f64())
        .unwrap_or(0.0);
    Ok(ShardMeta {
        file: file.to_path_buf(),
        shard,
        tile_px,
        inputs_hash,
        width,
        height,
        render_seconds,
        common: serde_json::Value::Object(obj.clone()),
    })
}

/// Checks that `metas` are the N shards of one render, each once; returns them ordered by index.
fn check_set(mut metas: Vec<ShardMeta>, output: &Path) -> Result<Vec<ShardMeta>, RenderError> {
    let first = &metas[0];
    for m in &metas[1..] {
        if m.shard.count != first.shard.count {
            return Err(refuse(format!(
                "{} is shard {} but {} is shard {}: shards of different splits",
                first.file.display(),
                first.shard,
                m.file.display(),
                m.shard
            )));
        }
        if m.inputs_hash != first.inputs_hash {
            return Err(refuse(format!(
                "{} and {} are shards of different inputs (inputs hash {} vs {}: camera, lens, scene, housing, white, dispersion, precision, spp or seed differ)",
                first.file.display(),
                m.file.display(),
                first.inputs_hash,
                m.inputs_hash
            )));
        }
        if m.tile_px != first.tile_px {
            return Err(refuse(format!(
                "{} has {} px tiles, {} has {} px tiles",
                first.file.display(),
                first.tile_px,
                m.file.display(),
                m.tile_px
            )));
        }
        if m.common != first.common {
            let (a, b) = (first.common.as_object(), m.common.as_object());
            let field = a
                .zip(b)
                .and_then(|(a, b)| {
                    a.keys()
                        .chain(b.keys())
                        .find(|k| a.get(*k) != b.get(*k))
                        .cloned()
                })
                .unwrap_or_default();
            return Err(refuse(format!(
                "{} and {} disagree on sidecar field `{field}`",
                first.file.display(),
                m.file.display()
            )));
        }
    }
    metas.sort_by_key(|m| m.shard.index);
    for pair in metas.windows(2) {
        if pair[0].shard.index == pair[1].shard.index {
            return Err(refuse(format!(
                "shard {} is given twice: {} and {}",
                pair[0].shard,
                pair[0].file.display(),
                pair[1].file.display()
            )));
        }
    }
    let n = metas[0].shard.count;
    let missing: Vec<String> = (1..=n)
        .filter(|k| !metas.iter().any(|m| m.shard.index == *k))
        .map(|k| {
            Shard { index: k, count: n }
                .output_path(output)
                .display()
                .to_string()
        })
        .collect();
    if !missing.is_empty() {
        return Err(refuse(format!(
            "{} of {n} shards missing: {}",
            missing.len(),
            missing.join(", ")
        )));
    }
    Ok(metas)
}

/// Merges the shard EXRs `shard_files` (all N shards of one render, any order) into `output`
/// with its PNG preview and sidecar (see the module docs). Nothing is written unless the set is
/// complete and consistent.
pub fn merge(shard_files: &[PathBuf], output: &Path) -> Result<MergeOutcome, RenderError> {
    merge_with(shard_files, output, true)
}

/// [`merge`], with the PNG preview only if `png` (without it the merge writes the EXR, its AOV
/// files and the sidecar; the preview is most of the merge's time at 16 M px).
pub fn merge_with(
    shard_files: &[PathBuf],
    output: &Path,
    png: bool,
) -> Result<MergeOutcome, RenderError> {
    let started = Instant::now();
    if shard_files.is_empty() {
        return Err(refuse("no shard files given".into()));
    }
    let metas = shard_files
        .iter()
        .map(|f| read_meta(f))
        .collect::<Result<Vec<_>, _>>()?;
    let metas = check_set(metas, output)?;
    for m in &metas {
        if m.file == output {
            return Err(refuse(format!(
                "the output {} is one of the shards",
                output.display()
            )));
        }
    }
    let (width, height, tile_px) = (metas[0].width, metas[0].height, metas[0].tile_px);
    if tile_px == 0 {
        return Err(refuse(format!(
            "{}: tile size 0",
            sidecar_path(&metas[0].file).display()
        )));
    }
    // Every file the merge writes must be writable before the shards are read.
    let png_path = output.with_extension("png");
    let side = sidecar_path(output);
    for p in [output, png_path.as_path(), side.as_path()] {
        crate::fsutil::check_writable(p).map_err(|source| RenderError::NotWritable {
            path: p.to_path_buf(),
            source,
        })?;
    }
    // AOVs (`OUT.shard-K-of-N.depth.exr` …, listed in the sidecars' `aovs`) merge the same way
    // into `OUT.depth.exr` …; every one must be writable before anything is read.
    let aov_names: Vec<String> = metas[0].common["aovs"]
        .as_array()
        .map(|a| {
            a.iter()
                .filter_map(|v| v.as_str().map(String::from))
                .collect()
        })
        .unwrap_or_default();
    let aov_path = |p: &Path, name: &str| p.with_extension(format!("{name}.exr"));
    for name in &aov_names {
        let p = aov_path(output, name);
        crate::fsutil::check_writable(&p).map_err(|source| RenderError::NotWritable {
            path: p.clone(),
            source,
        })?;
    }
    let n = metas[0].shard.count;
    let grid = Grid {
        width,
        height,
        tile_px,
        n,
    };
    let files: Vec<PathBuf> = metas.iter().map(|m| m.file.clone()).collect();
    let merged = join(&files, &grid)?;
    let mut aov_images = Vec::with_capacity(aov_names.len());
    for name in &aov_names {
        let files: Vec<PathBuf> = files.iter().map(|f| aov_path(f, name)).collect();
        aov_images.push((aov_path(output, name), join(&files, &grid)?));
    }
    let join_seconds = started.elapsed().as_secs_f64();
    let layers = merged.layers();
    let (blocks_copied, blocks_recompressed) = std::iter::once(&merged)
        .chain(aov_images.iter().map(|(_, j)| j))
        .fold((0, 0), |(c, r), j| (c + j.copied, r + j.recompressed));
    let render_seconds: f64 = metas.iter().map(|m| m.render_seconds).sum();
    let mut meta = metas[0].common.clone();
    meta["render_seconds"] = serde_json::json!(render_seconds);
    meta["merged_shards"] = serde_json::json!(n);
    let json = serde_json::to_vec_pretty(&meta).expect("metadata serialises");
    // The same order as a render's outputs: AOV files, preview, sidecar, then the EXR (renamed
    // into place last, its presence means the set is complete).
    for (path, img) in aov_images {
        write_atomic_with(&path, |f| img.write(f).map_err(crate::fsutil::exr_io_error))?;
    }
    let png_started = Instant::now();
    if png {
        if let Some(png) = merged.png_preview()? {
            write_atomic(&png_path, &png)?;
        }
    }
    let png_seconds = if png {
        png_started.elapsed().as_secs_f64()
    } else {
        // A preview left by an earlier merge would not show this EXR.
        let _ = std::fs::remove_file(&png_path);
        0.0
    };
    write_atomic(&side, &json)?;
    write_atomic_with(output, |f| {
        merged.write(f).map_err(crate::fsutil::exr_io_error)
    })?;
    Ok(MergeOutcome {
        output: output.to_path_buf(),
        shards: n,
        width,
        height,
        layers,
        render_seconds,
        merge_seconds: started.elapsed().as_secs_f64(),
        join_seconds,
        png_seconds,
        blocks_copied,
        blocks_recompressed,
    })
}

/// The tile grid of a sharded render.
struct Grid {
    width: usize,
    height: usize,
    tile_px: usize,
    /// Shard count N.
    n: u32,
}

/// Joins `files` (shard 1 … N of one image, in order) block by block (see
/// [`super::exr_blocks::join`]): each block's parts are its intersections with the render's
/// tiles, owned by the tiles' shards.
fn join(files: &[PathBuf], grid: &Grid) -> Result<Joined, RenderError> {
    let all = tiles(grid.width, grid.height, grid.tile_px);
    let per_row = tiles_per_row(&all);
    let n_tiles = all.len();
    let tp = grid.tile_px;
    let parts = |b: &Tile| -> Vec<(Tile, u32)> {
        let mut out = Vec::new();
        if b.w == 0 || b.h == 0 {
            return out;
        }
        for tr in b.row0 / tp..=(b.row0 + b.h - 1) / tp {
            for tc in b.col0 / tp..=(b.col0 + b.w - 1) / tp {
                let i = tr * per_row + tc;
                let Some(t) = all.get(i) else { continue };
                let (c0, r0) = (t.col0.max(b.col0), t.row0.max(b.row0));
                let (c1, r1) = (
                    (t.col0 + t.w).min(b.col0 + b.w),
                    (t.row0 + t.h).min(b.row0 + b.h),
                );
                if c1 > c0 && r1 > r0 {
                    let part = Tile {
                        col0: c0,
                        row0: r0,
                        w: c1 - c0,
                        h: r1 - r0,
                    };
                    out.push((part, Shard::owner(grid.n, i, per_row, n_tiles)));
                }
            }
        }
        out
    };
    exr_blocks::join(files, grid.width, grid.height, &parts)
}
