//! Shards: one render split into N independent pieces (for N machines or N Slurm array tasks)
//! that [`super::merge`] joins into the file the render in one piece writes, byte for byte.
//!
//! A pixel's value depends only on (camera, scene, spp, seed, precision, its index): its sample
//! stream is seeded by `(seed, row · width + col)` and summed in sample order (see
//! [`super::tile`]). So any subset of tiles can be rendered anywhere and the pieces copied
//! together.
//!
//! **Assignment** (fixed; part of the file format, named [`ASSIGNMENT`]): the sensor's tiles in
//! row-major order, `i = r · tiles_per_row + c` for tile row `r` of `R` and column `c`. With
//! `q = ⌊R / N⌋`, the first `q · N` tile rows are dealt out whole, round robin: row `r` to shard
//! `(r mod N) + 1`. The last `R mod N` rows are dealt tile by tile, numbered `j` from the first of
//! them: tile j to shard `(j mod N) + 1`, and when N divides the tiles per row (each row would then
//! start at shard 1, and shards would get whole columns) each of these rows is shifted by one
//! more, `((j + row) mod N) + 1`. So the shards' tile counts differ by at most one, every shard has
//! rows spread over the whole sensor (the bright centre and the vignetted top and bottom alike,
//! and each row its vignetted left and right ends), and (32 px tiles being two 16-line ZIP blocks
//! of the EXR) all but the last `R mod N` tile rows of the merged file are copied from their shard
//! as compressed bytes (see [`super::exr_blocks`]). The first assignment (`round-robin-1`, tile by
//! tile everywhere) balanced as well but made every block of the EXR shared by several shards, so
//! the merge had to decode and re-encode the whole image.
//!
//! Shard K of N of the output `OUT.exr` is written to `OUT.shard-K-of-N.exr` (full frame, the
//! tiles of other shards black) with a sidecar `OUT.shard-K-of-N.exr.json` that carries the
//! render's metadata, the inputs hash of the whole render and a `shard` object
//! (`index`, `count`, `tile_px`, `assignment`); no PNG preview. Its checkpoint is
//! `OUT.shard-K-of-N.exr.ckpt` and records the shard, so each shard resumes on its own.
use std::fmt;
use std::path::{Path, PathBuf};
use std::str::FromStr;

use super::Tile;

/// Name of the tile assignment (stored in each shard's sidecar; [`super::merge`] refuses others).
pub const ASSIGNMENT: &str = "rows-then-tiles-1";

/// Shard `index` of `count` (1 ≤ index ≤ count).
#[derive(Debug, Clone, Copy, PartialEq, Eq, serde::Serialize, serde::Deserialize)]
pub struct Shard {
    /// K, from 1.
    pub index: u32,
    /// N, the number of shards.
    pub count: u32,
}

/// A `--shard` value that is not `K/N` with 1 ≤ K ≤ N.
#[derive(Debug, Clone, PartialEq, Eq, thiserror::Error)]
#[error("shard {given:?}: {reason} (expected K/N with 1 ≤ K ≤ N, e.g. 2/8)")]
pub struct ShardParseError {
    /// What was given.
    pub given: String,
    /// Why it was refused.
    pub reason: String,
}

impl Shard {
    /// Shard `index` of `count`, checked.
    pub fn new(index: u32, count: u32) -> Result<Self, ShardParseError> {
        let bad = |reason: &str| ShardParseError {
            given: format!("{index}/{count}"),
            reason: reason.into(),
        };
        if count == 0 {
            return Err(bad("N must be ≥ 1"));
        }
        if index == 0 || index > count {
            return Err(bad("K must be between 1 and N"));
        }
        Ok(Shard { index, count })
    }

    /// The shard a tile belongs to (see the module docs), `1..=count`, for a tiling of `n_tiles`
    /// tiles, `tiles_per_row` per row.
    pub fn owner(count: u32, tile_index: usize, tiles_per_row: usize, n_tiles: usize) -> u32 {
        let (n, per_row) = (count.max(1) as usize, tiles_per_row.max(1));
        let rows = n_tiles.div_ceil(per_row);
        let whole = rows / n * n;
        let r = tile_index / per_row;
        if r < whole {
            return (r % n) as u32 + 1;
        }
        let j = tile_index - whole * per_row;
        let shift = if per_row % n == 0 { r - whole } else { 0 };
        ((j + shift) % n) as u32 + 1
    }

    /// Whether tile `tile_index` of a tiling of `n_tiles` tiles, `tiles_per_row` per row, is this
    /// shard's.
    pub fn owns(&self, tile_index: usize, tiles_per_row: usize, n_tiles: usize) -> bool {
        Self::owner(self.count, tile_index, tiles_per_row, n_tiles) == self.index
    }

    /// Indices (row-major) of this shard's tiles among `n_tiles`, `tiles_per_row` per row.
    pub fn tile_indices(&self, n_tiles: usize, tiles_per_row: usize) -> Vec<usize> {
        (0..n_tiles)
            .filter(|&i| self.owns(i, tiles_per_row, n_tiles))
            .collect()
    }

    /// The file this shard writes for the output `out`: `OUT.shard-K-of-N.EXT`.
    pub fn output_path(&self, out: &Path) -> PathBuf {
        let stem = out
            .file_stem()
            .map(|s| s.to_string_lossy().into_owned())
            .unwrap_or_default();
        let name = match out.extension() {
            Some(ext) => format!(
                "{stem}.shard-{}-of-{}.{}",
                self.index,
                self.count,
                ext.to_string_lossy()
            ),
            None => format!("{stem}.shard-{}-of-{}", self.index, self.count),
        };
        out.with_file_name(name)
    }
}

/// Tiles per row of a tiling (the tiles of [`super::tiles`], row-major).
pub fn tiles_per_row(tiles: &[Tile]) -> usize {
    tiles.iter().take_while(|t| t.row0 == 0).count().max(1)
}

impl fmt::Display for Shard {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        write!(f, "{}/{}", self.index, self.count)
    }
}

impl FromStr for Shard {
    type Err = ShardParseError;

    fn from_str(s: &str) -> Result<Self, Self::Err> {
        let bad = |reason: &str| ShardParseError {
            given: s.into(),
            reason: reason.into(),
        };
        let (k, n) = s.split_once('/').ok_or_else(|| bad("no '/'"))?;
        let k: u32 = k
            .trim()
            .parse()
            .map_err(|_| bad("K is not a whole number"))?;
        let n: u32 = n
            .trim()
            .parse()
            .map_err(|_| bad("N is not a whole number"))?;
        Shard::new(k, n).map_err(|e| bad(&e.reason))
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn every_tile_has_exactly_one_shard_and_shards_are_balanced() {
        // 37 × 37 tiles (the paper sensor at 32 px tiles), 32 × 32 and 125 × 125 (4000 px), 2 to
        // 16 shards and more shards than rows: sizes differ by at most one.
        for per_row in [37usize, 32, 125] {
            let n_tiles = per_row * per_row;
            for n in (2..=16u32).chain([40, 200]) {
                let mut sizes = vec![0usize; n as usize];
                for i in 0..n_tiles {
                    let owners: Vec<u32> = (1..=n)
                        .filter(|&k| Shard { index: k, count: n }.owns(i, per_row, n_tiles))
                        .collect();
                    assert_eq!(owners.len(), 1);
                    sizes[owners[0] as usize - 1] += 1;
                }
                let (lo, hi) = (sizes.iter().min().unwrap(), sizes.iter().max().unwrap());
                assert!(hi - lo <= 1, "{per_row} per row, {n} shards: {sizes:?}");
            }
        }
        // 37 rows in 8 shards: rows 0…31 whole (row r to shard r mod 8 + 1), rows 32…36 shared.
        let whole_rows = |n: u32| {
            (0..37)
                .filter(|r| {
                    let o = Shard::owner(n, r * 37, 37, 37 * 37);
                    (0..37).all(|c| Shard::owner(n, r * 37 + c, 37, 37 * 37) == o)
                })
                .count()
        };
        assert_eq!(whole_rows(8), 32);
        assert_eq!(Shard::owner(8, 9 * 37 + 5, 37, 37 * 37), 2);
        // With as many shards as tiles per row in the shared rows, no shard gets a whole column
        // there: 5 rows of 4 tiles in 4 shards (row 4 is shared).
        let s = Shard { index: 1, count: 4 };
        let cols: std::collections::BTreeSet<usize> = s
            .tile_indices(20, 4)
            .iter()
            .filter(|i| *i / 4 == 4)
            .map(|i| i % 4)
            .collect();
        assert_eq!(cols.len(), 1);
        let shared: Vec<u32> = (16..20).map(|i| Shard::owner(4, i, 4, 20)).collect();
        assert_eq!(shared, [1, 2, 3, 4]);
    }

    #[test]
    fn parse_and_paths() {
        let s: Shard = "2/8".parse().unwrap();
        assert_eq!(s, Shard { index: 2, count: 8 });
        assert_eq!(
            s.output_path(Path::new("out/raw.exr")),
            Path::new("out/raw.shard-2-of-8.exr")
        );
        for bad in ["0/3", "4/3", "1/0", "x/3", "3"] {
            assert!(bad.parse::<Shard>().is_err(), "{bad}");
        }
    }
}
