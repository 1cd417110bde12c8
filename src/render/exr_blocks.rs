//! EXR files at the level of their compressed blocks (the `exr` crate's `block` API): the render's
//! RGB writer and the block-by-block join that [`super::merge`] uses.
//!
//! An EXR stores its pixels in independently compressed blocks (ZIP16: 16 scan lines, full width).
//! A block's compressed bytes are a function of its pixels and the header alone, so:
//! - **Writing** ([`write_rgb_exr`]): every block is compressed by the same `exr` routine its image
//!   writer uses, with the header that writer infers, so the file is byte-identical to
//!   `Image::write().to_buffered()` (tested against it in `tests/render_shard.rs`). A block whose
//!   pixels are all zero (most of a shard's frame) reuses the compressed bytes of the first zero
//!   block of its size instead of compressing again. Blocks compress in parallel (rayon) and are
//!   written in increasing line order, so the bytes do not depend on the thread count.
//! - **Joining** ([`join`]): a block whose pixels all belong to one shard is copied from that
//!   shard's file as compressed bytes, without decoding; only a block shared by several shards is
//!   decompressed from each of them, joined and compressed again. With the shard assignment of
//!   [`super::shard`] (whole tile rows, 32 px = two ZIP16 blocks) that is at most the last
//!   `N − 1` tile rows.
use std::collections::HashMap;
use std::io::{BufReader, Seek, Write};
use std::path::{Path, PathBuf};

use exr::block::chunk::{Chunk, CompressedBlock, CompressedScanLineBlock};
use exr::block::writer::ChunksWriter;
use exr::block::{BlockIndex, UncompressedBlock};
use exr::compression::Compression;
use exr::meta::attribute::SampleType;
use exr::meta::header::Header;
use exr::meta::{BlockDescription, Headers, MetaData};
use rayon::prelude::*;

use super::{Image, RenderError, Tile};

/// The headers `exr`'s image writer gives the render's RGB EXR: one layer `raw`, f32 R, G, B,
/// ZIP16 scan lines ([`exr::prelude::Encoding::SMALL_LOSSLESS`]).
fn rgb_headers(width: usize, height: usize) -> Headers {
    use exr::prelude::{Encoding, Layer, LayerAttributes, SpecificChannels, Vec2, WritableImage};
    let channels = SpecificChannels::rgb(|_: Vec2<usize>| (0.0_f32, 0.0_f32, 0.0_f32));
    let layer = Layer::new(
        (width, height),
        LayerAttributes::named("raw"),
        Encoding::SMALL_LOSSLESS,
        channels,
    );
    exr::image::Image::from_layer(layer)
        .write()
        .infer_meta_data()
}

/// Whether blocks of equal size and equal pixels compress to equal bytes wherever they are
/// (true of the position-independent codecs; the zero-block reuse is limited to them).
fn position_independent(header: &Header) -> bool {
    matches!(
        header.compression,
        Compression::Uncompressed | Compression::RLE | Compression::ZIP1 | Compression::ZIP16
    ) && matches!(header.blocks, BlockDescription::ScanLines)
}

/// A scan-line chunk with the compressed pixels `bytes` at block `index` of `header`.
fn scan_line_chunk(header: &Header, index: &BlockIndex, bytes: Vec<u8>) -> Chunk {
    Chunk {
        layer_index: index.layer,
        compressed_block: CompressedBlock::ScanLine(CompressedScanLineBlock {
            y_coordinate: index.pixel_position.y() as i32
                + header.own_attributes.layer_position.y(),
            compressed_pixels_le: bytes,
        }),
    }
}

/// Compresses `blocks` (in parallel) and writes them with `headers`, in the given order, to `out`.
/// `None` data marks an all-zero block: its compressed bytes are shared with the other zero blocks
/// of its size (see the module docs).
fn write_blocks(
    out: impl Write + Seek,
    headers: Headers,
    blocks: Vec<(usize, BlockIndex, Option<Vec<u8>>)>,
) -> exr::error::UnitResult {
    let compressed: Vec<(usize, BlockIndex, Option<Chunk>)> = blocks
        .into_par_iter()
        .map(|(i, index, data)| {
            data.map(|data| UncompressedBlock { index, data }.compress_to_chunk(&headers))
                .transpose()
                .map(|c| (i, index, c))
        })
        .collect::<Result<_, _>>()?;
    let mut zero: HashMap<(usize, usize, usize), Vec<u8>> = HashMap::new();
    let mut chunks = Vec::with_capacity(compressed.len());
    for (i, index, chunk) in compressed {
        let chunk = match chunk {
            Some(c) => c,
            None => {
                let header = &headers[index.layer];
                let key = (index.layer, index.pixel_size.x(), index.pixel_size.y());
                let bytes = match zero.entry(key) {
                    std::collections::hash_map::Entry::Occupied(e) => e.get().clone(),
                    std::collections::hash_map::Entry::Vacant(e) => {
                        let data =
                            vec![0u8; header.channels.bytes_per_pixel * index.pixel_size.area()];
                        let c = UncompressedBlock { index, data }.compress_to_chunk(&headers)?;
                        match c.compressed_block {
                            CompressedBlock::ScanLine(s) => {
                                e.insert(s.compressed_pixels_le).clone()
                            }
                            _ => unreachable!("zero blocks are reused for scan lines only"),
                        }
                    }
                };
                scan_line_chunk(header, &index, bytes)
            }
        };
        chunks.push((i, chunk));
    }
    exr::block::write(out, headers, true, |_, writer| {
        for (i, chunk) in chunks {
            writer.write_chunk(i, chunk)?;
        }
        Ok(())
    })
}

/// Writes `image` as the render's f32 RGB EXR (layer `raw`, ZIP16), byte-identical to `exr`'s
/// image writer (see the module docs).
pub(super) fn write_rgb_exr(image: &Image, out: impl Write + Seek) -> exr::error::UnitResult {
    let (w, h) = (image.width, image.height);
    let headers = rgb_headers(w, h);
    let header = &headers[0];
    // The header lists the channels alphabetically (B, G, R); a block stores, line by line, each
    // channel's samples in that order, native-endian.
    let order: Vec<usize> = header
        .channels
        .list
        .iter()
        .map(|c| {
            if c.name.eq("R") {
                0
            } else if c.name.eq("G") {
                1
            } else {
                2
            }
        })
        .collect();
    let reuse_zero = position_independent(header);
    let blocks: Vec<(usize, BlockIndex)> =
        exr::block::enumerate_ordered_header_block_indices(&headers).collect();
    let blocks = blocks
        .into_par_iter()
        .map(|(i, index)| {
            let (x0, y0) = (index.pixel_position.x(), index.pixel_position.y());
            let (bw, bh) = (index.pixel_size.x(), index.pixel_size.y());
            let rows = (y0..y0 + bh).map(|y| &image.pixels[y * w + x0..y * w + x0 + bw]);
            if reuse_zero
                && rows
                    .clone()
                    .all(|r| r.iter().all(|p| p.iter().all(|v| v.to_bits() == 0)))
            {
                return (i, index, None);
            }
            let mut data = Vec::with_capacity(bw * bh * 12);
            for row in rows {
                for &c in &order {
                    for p in row {
                        data.extend_from_slice(&p[c].to_ne_bytes());
                    }
                }
            }
            (i, index, Some(data))
        })
        .collect();
    write_blocks(out, headers, blocks)
}

/// Shards' blocks joined into one file's (see [`join`]).
pub(super) struct Joined {
    meta: MetaData,
    /// (index in its header, chunk), in file order.
    chunks: Vec<(usize, Chunk)>,
    /// Blocks copied as compressed bytes.
    pub copied: usize,
    /// Blocks decompressed, joined and compressed again.
    pub recompressed: usize,
}

fn decode_error(path: &Path, e: impl std::fmt::Display) -> RenderError {
    RenderError::Decode {
        path: path.to_path_buf(),
        reason: e.to_string(),
    }
}

fn refuse(reason: String) -> RenderError {
    RenderError::Merge { reason }
}

/// The layers of `headers` for messages: name, size, channels and their sample types.
fn describe(headers: &[Header]) -> String {
    headers
        .iter()
        .map(|h| {
            let name = h
                .own_attributes
                .layer_name
                .as_ref()
                .map(|t| t.to_string())
                .unwrap_or_default();
            let ch: Vec<String> = h
                .channels
                .list
                .iter()
                .map(|c| format!("{}:{:?}", c.name, c.sample_type))
                .collect();
            format!(
                "{name:?} {}×{} [{}] {:?}",
                h.layer_size.x(),
                h.layer_size.y(),
                ch.join(" "),
                h.compression
            )
        })
        .collect::<Vec<_>>()
        .join(", ")
}

/// The block (layer, position, size, level) a chunk of `meta` holds.
fn chunk_index(meta: &MetaData, chunk: &Chunk) -> exr::error::Result<BlockIndex> {
    let header = meta
        .headers
        .get(chunk.layer_index)
        .ok_or_else(|| exr::error::Error::Invalid("chunk layer index".into()))?;
    let coords = header.get_block_data_indices(&chunk.compressed_block)?;
    let abs = header.get_absolute_block_pixel_coordinates(coords)?;
    Ok(BlockIndex {
        layer: chunk.layer_index,
        pixel_position: abs.position.to_usize("block position")?,
        pixel_size: abs.size,
        level: coords.level_index,
    })
}

/// Copies the pixels of `part` (layer coordinates) from block `src` to block `dst` (both the data
/// of block `index` of `header`).
fn copy_part(header: &Header, index: &BlockIndex, part: &Tile, src: &[u8], dst: &mut [u8]) {
    let bw = index.pixel_size.x();
    let line = header.channels.bytes_per_pixel * bw;
    let (bx, by) = (index.pixel_position.x(), index.pixel_position.y());
    for y in part.row0..part.row0 + part.h {
        let mut at = (y - by) * line;
        for c in &header.channels.list {
            let s = c.sample_type.bytes_per_sample();
            let a = at + (part.col0 - bx) * s;
            dst[a..a + part.w * s].copy_from_slice(&src[a..a + part.w * s]);
            at += bw * s;
        }
    }
}

/// Joins `files` (shard 1 … N of one EXR, in order; all with the same headers, layers `width` ×
/// `height` px): `parts(block)` splits a block's rectangle into the parts each shard owns (layer
/// coordinates, shard index from 1). Single-owner blocks are copied compressed; the others are
/// decompressed from each owner, joined and compressed again.
pub(super) fn join(
    files: &[PathBuf],
    width: usize,
    height: usize,
    parts: &dyn Fn(&Tile) -> Vec<(Tile, u32)>,
) -> Result<Joined, RenderError> {
    let open = |file: &Path| {
        let f = std::fs::File::open(file).map_err(|source| RenderError::Io {
            path: file.to_path_buf(),
            source,
        })?;
        exr::block::read(BufReader::new(f), false).map_err(|e| decode_error(file, e))
    };
    let first = open(&files[0])?;
    let meta = first.meta_data().clone();
    let headers = &meta.headers;
    for h in headers.iter() {
        if (h.layer_size.x(), h.layer_size.y()) != (width, height) {
            return Err(refuse(format!(
                "{}: a layer is {} × {} px, the sidecar says {width} × {height}",
                files[0].display(),
                h.layer_size.x(),
                h.layer_size.y()
            )));
        }
        if h.channels.list.iter().any(|c| c.sampling.area() != 1) || h.deep {
            return Err(refuse(format!(
                "{}: subsampled channels or deep data are not merged",
                files[0].display()
            )));
        }
    }
    drop(first);
    // The plan: every block, its parts and owners.
    struct Slot {
        index_in_header: usize,
        index: BlockIndex,
        parts: Vec<(Tile, u32)>,
        single: Option<u32>,
    }
    let mut slots = Vec::new();
    let mut slot_of = HashMap::new();
    for (i, index) in exr::block::enumerate_ordered_header_block_indices(headers) {
        if index.level != exr::math::Vec2(0, 0) {
            return Err(refuse(format!(
                "{}: mip or rip levels are not merged",
                files[0].display()
            )));
        }
        let rect = Tile {
            col0: index.pixel_position.x(),
            row0: index.pixel_position.y(),
            w: index.pixel_size.x(),
            h: index.pixel_size.y(),
        };
        let parts = parts(&rect);
        let single = parts
            .first()
            .map(|p| p.1)
            .filter(|k| parts.iter().all(|p| p.1 == *k));
        slot_of.insert(index, slots.len());
        slots.push(Slot {
            index_in_header: i,
            index,
            parts,
            single,
        });
    }
    let mut chunks: Vec<Option<Chunk>> = vec![None; slots.len()];
    let mut mixed: Vec<Option<Vec<u8>>> = vec![None; slots.len()];
    for (k, file) in (1u32..).zip(files) {
        let mut seen = vec![false; slots.len()];
        let reader = open(file)?;
        if reader.meta_data().headers != meta.headers {
            return Err(refuse(format!(
                "{} has layers {} but {} has {}",
                file.display(),
                describe(reader.headers()),
                files[0].display(),
                describe(headers)
            )));
        }
        let needed = |index: &BlockIndex| {
            slot_of
                .get(index)
                .is_some_and(|&s| slots[s].parts.iter().any(|p| p.1 == k))
        };
        let chunk_reader = reader
            .filter_chunks(false, |_, _, index| needed(&index))
            .map_err(|e| decode_error(file, e))?;
        for chunk in chunk_reader {
            let chunk = chunk.map_err(|e| decode_error(file, e))?;
            let index = chunk_index(&meta, &chunk).map_err(|e| decode_error(file, e))?;
            let Some(&s) = slot_of.get(&index) else {
                return Err(decode_error(file, "a block outside the image"));
            };
            let slot = &slots[s];
            seen[s] = true;
            if slot.single == Some(k) {
                chunks[s] = Some(chunk);
                continue;
            }
            let block = UncompressedBlock::decompress_chunk(chunk, &meta, false)
                .map_err(|e| decode_error(file, e))?;
            let header = &headers[index.layer];
            let dst = mixed[s].get_or_insert_with(|| vec![0u8; block.data.len()]);
            for (part, owner) in &slot.parts {
                if *owner == k {
                    copy_part(header, &index, part, &block.data, dst);
                }
            }
        }
        // Every block this shard owns a part of must have been in its file.
        if let Some(s) =
            (0..slots.len()).find(|&s| slots[s].parts.iter().any(|p| p.1 == k) && !seen[s])
        {
            return Err(decode_error(
                file,
                format!(
                    "the block at line {} of layer {} is missing",
                    slots[s].index.pixel_position.y(),
                    slots[s].index.layer
                ),
            ));
        }
    }
    let recompressed: Vec<(usize, Chunk)> = mixed
        .into_par_iter()
        .enumerate()
        .filter_map(|(s, data)| data.map(|d| (s, d)))
        .map(|(s, data)| {
            UncompressedBlock {
                index: slots[s].index,
                data,
            }
            .compress_to_chunk(headers)
            .map(|c| (s, c))
        })
        .collect::<Result<_, _>>()
        .map_err(|e| refuse(format!("recompressing a joined block: {e}")))?;
    let n_recompressed = recompressed.len();
    for (s, c) in recompressed {
        chunks[s] = Some(c);
    }
    let mut out = Vec::with_capacity(slots.len());
    for (slot, chunk) in slots.iter().zip(chunks) {
        let chunk = chunk.ok_or_else(|| {
            refuse(format!(
                "no shard holds the block at line {} of layer {}",
                slot.index.pixel_position.y(),
                slot.index.layer
            ))
        })?;
        out.push((slot.index_in_header, chunk));
    }
    Ok(Joined {
        meta,
        copied: out.len() - n_recompressed,
        recompressed: n_recompressed,
        chunks: out,
    })
}

impl Joined {
    /// Layers of the file.
    pub(super) fn layers(&self) -> usize {
        self.meta.headers.len()
    }

    /// The RGB image of the first layer with f32 R, G and B channels (for the PNG preview), decoded
    /// from the joined blocks; `None` without such a layer.
    pub(super) fn rgb_image(&self) -> Result<Option<Image>, RenderError> {
        let Some((layer, header)) = self.rgb_layer() else {
            return Ok(None);
        };
        let (w, h) = (header.layer_size.x(), header.layer_size.y());
        let blocks = self.decode_layer(layer)?;
        let mut pixels = vec![[0.0_f32; 3]; w * h];
        for b in &blocks {
            let (bx, by) = (b.index.pixel_position.x(), b.index.pixel_position.y());
            let (bw, bh) = (b.index.pixel_size.x(), b.index.pixel_size.y());
            let line = header.channels.bytes_per_pixel * bw;
            let mut offset = 0;
            for c in &header.channels.list {
                let s = c.sample_type.bytes_per_sample();
                let comp = if c.name.eq("R") {
                    Some(0)
                } else if c.name.eq("G") {
                    Some(1)
                } else if c.name.eq("B") {
                    Some(2)
                } else {
                    None
                };
                if let Some(comp) = comp {
                    for y in 0..bh {
                        let at = y * line + offset;
                        let row = &mut pixels[(by + y) * w + bx..(by + y) * w + bx + bw];
                        for (x, p) in row.iter_mut().enumerate() {
                            let v = &b.data[at + x * 4..at + x * 4 + 4];
                            p[comp] = f32::from_ne_bytes([v[0], v[1], v[2], v[3]]);
                        }
                    }
                }
                offset += bw * s;
            }
        }
        Ok(Some(Image {
            width: w,
            height: h,
            pixels,
        }))
    }

    /// The PNG preview of the first layer with f32 R, G and B channels, by the same encoder as a
    /// render's ([`super::output::encode_png_preview_rows`], so the same bytes), decoded from the
    /// joined blocks without assembling an [`Image`]: each row is read from its decoded block.
    /// `None` without such a layer.
    pub(super) fn png_preview(&self) -> Result<Option<Vec<u8>>, RenderError> {
        let Some((layer, header)) = self.rgb_layer() else {
            return Ok(None);
        };
        if !matches!(header.blocks, BlockDescription::ScanLines) {
            return match self.rgb_image()? {
                Some(img) => super::output::encode_png_preview(&img).map(Some),
                None => Ok(None),
            };
        }
        let (w, h) = (header.layer_size.x(), header.layer_size.y());
        let blocks = self.decode_layer(layer)?;
        // Scan-line blocks span the width; row y is line y − y0 of the block starting at y0.
        let mut block_of_row = vec![usize::MAX; h];
        for (i, b) in blocks.iter().enumerate() {
            let (bx, bw) = (b.index.pixel_position.x(), b.index.pixel_size.x());
            if (bx, bw) != (0, w) {
                return Err(refuse(format!(
                    "a scan-line block at line {} is {bw} px wide from x = {bx}, not the layer's {w}",
                    b.index.pixel_position.y()
                )));
            }
            let y0 = b.index.pixel_position.y();
            for row in block_of_row
                .iter_mut()
                .skip(y0)
                .take(b.index.pixel_size.y())
            {
                *row = i;
            }
        }
        if let Some(y) = block_of_row.iter().position(|&b| b == usize::MAX) {
            return Err(refuse(format!("no block holds line {y} of the RGB layer")));
        }
        // Byte offset of R, G and B within a block's line of `w` px.
        let line = header.channels.bytes_per_pixel * w;
        let mut offsets = [0usize; 3];
        let mut at = 0;
        for c in &header.channels.list {
            for (comp, name) in ["R", "G", "B"].iter().enumerate() {
                if c.name.eq(name) {
                    offsets[comp] = at;
                }
            }
            at += w * c.sample_type.bytes_per_sample();
        }
        let fill = |y: usize, row: &mut [[f32; 3]]| {
            let b = &blocks[block_of_row[y]];
            let base = (y - b.index.pixel_position.y()) * line;
            for (comp, off) in offsets.iter().enumerate() {
                let src = &b.data[base + off..base + off + 4 * w];
                for (p, v) in row.iter_mut().zip(src.chunks_exact(4)) {
                    p[comp] = f32::from_ne_bytes([v[0], v[1], v[2], v[3]]);
                }
            }
        };
        super::output::encode_png_preview_rows(w, h, &fill).map(Some)
    }

    /// The first layer with f32 R, G and B channels.
    fn rgb_layer(&self) -> Option<(usize, &Header)> {
        self.meta.headers.iter().enumerate().find(|(_, h)| {
            ["R", "G", "B"].iter().all(|n| {
                h.channels
                    .list
                    .iter()
                    .any(|c| c.name.eq(n) && c.sample_type == SampleType::F32)
            })
        })
    }

    /// Every block of `layer`, decompressed (in parallel).
    fn decode_layer(&self, layer: usize) -> Result<Vec<UncompressedBlock>, RenderError> {
        self.chunks
            .par_iter()
            .filter(|(_, c)| c.layer_index == layer)
            .map(|(_, c)| UncompressedBlock::decompress_chunk(c.clone(), &self.meta, false))
            .collect::<Result<_, _>>()
            .map_err(|e| refuse(format!("decoding a joined block: {e}")))
    }

    /// Writes the joined file to `out`.
    pub(super) fn write(self, out: impl Write + Seek) -> exr::error::UnitResult {
        exr::block::write(out, self.meta.headers, true, |_, writer| {
            for (i, chunk) in self.chunks {
                writer.write_chunk(i, chunk)?;
            }
            Ok(())
        })
    }
}
