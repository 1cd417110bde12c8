//! Micro-image calibration of an FPC from its white image: each microlens's micro-image centre
//! (MIC), its lens type and the usable micro-image radius.
//!
//! The MIC of each microlens is first predicted from the camera geometry (the chief ray from the
//! exit-pupil centre through the microlens's principal points, [`mic_position_mm`]), then refined
//! to the intensity centroid of the white image over a disc of 0.4 MIC pitches around the
//! prediction (two iterations).
//!
//! **Lens types** of a multi-focus array are estimated from the white image: each type images the
//! exit pupil at its own distance 1 / (1/f_t − 1/a_xp), so the pupil's rim is blurred on the sensor
//! by D · |B − b_t| / b_t, a different amount per type (e.g. 8.1, 6.7 and 4.9 px for the three
//! types of a Keplerian Batis design on 25 px micro-images). The edge sharpness of each
//! micro-image (mean squared gradient over its inscribed disc, over its squared core brightness)
//! is clustered into as many groups as there are types (1-D k-means on its logarithm), and the
//! groups are named by the predicted blur: the sharpest group is the type with the least blur.
//! When two types' predicted blurs lie within 10 % of each other the white image cannot tell them
//! apart and the camera file's lattice pattern ([`crate::camera::Mla::lens_type`]) is used
//! ([`MicroImages::lens_types_from_white`] says which).
use crate::camera::raygen::mic_position_mm;
use crate::camera::Camera;
use crate::lightfield::{LightFieldError, PlanarImage};

/// One calibrated micro-image.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct MicroImage {
    /// Lattice index (i, j) of its microlens.
    pub ij: (u32, u32),
    /// Its microlens centre in the MLA frame, mm.
    pub lens_mm: [f64; 2],
    /// MIC in pixel coordinates (x right, y down; pixel centres at integers).
    pub centre_px: [f64; 2],
    /// Lens type.
    pub lens_type: u8,
}

/// The calibrated micro-images of a sensor.
#[derive(Debug, Clone)]
pub struct MicroImages {
    /// Every micro-image whose disc lies on the sensor, in lattice order.
    pub images: Vec<MicroImage>,
    /// Index into `images` by lattice (i, j) (`usize::MAX`: not on the sensor).
    index: Vec<usize>,
    /// Lattice size.
    count: (u32, u32),
    /// MIC pitch (mean distance to the lattice neighbours), px.
    pub pitch_px: f64,
    /// Usable micro-image radius, px (0.5 pitch).
    pub radius_px: f64,
    /// Lens types estimated from the white image (true) or taken from the camera file's pattern.
    pub lens_types_from_white: bool,
    /// Fraction of micro-images whose estimated type is the camera file's (1 when from the file).
    pub lens_type_agreement: f64,
}

/// Sensor mm (x right, y up, origin at the centre) → pixel coordinates of `camera`.
pub fn sensor_to_px(camera: &Camera, x_mm: f64, y_mm: f64) -> [f64; 2] {
    let s = camera.sensor.s_px_mm;
    [
        x_mm / s + 0.5 * f64::from(camera.sensor.width_px) - 0.5,
        0.5 * f64::from(camera.sensor.height_px) - 0.5 - y_mm / s,
    ]
}

fn centroid(white: &PlanarImage, c: [f64; 2], r: f64) -> Option<[f64; 2]> {
    let (x0, x1) = (
        (c[0] - r).floor().max(0.0) as usize,
        (c[0] + r).ceil() as usize,
    );
    let (y0, y1) = (
        (c[1] - r).floor().max(0.0) as usize,
        (c[1] + r).ceil() as usize,
    );
    let (mut sw, mut sx, mut sy) = (0.0, 0.0, 0.0);
    for y in y0..=y1.min(white.height - 1) {
        for x in x0..=x1.min(white.width - 1) {
            let (dx, dy) = (x as f64 - c[0], y as f64 - c[1]);
            if dx * dx + dy * dy > r * r {
                continue;
            }
            let w = f64::from(white.data[y * white.width + x]).max(0.0);
            sw += w;
            sx += w * x as f64;
            sy += w * y as f64;
        }
    }
    (sw > 0.0).then(|| [sx / sw, sy / sw])
}

impl MicroImages {
    /// Calibrates from the white image `white` (luminance or first channel used) of `camera`.
    pub fn calibrate(camera: &Camera, white: &PlanarImage) -> Result<MicroImages, LightFieldError> {
        let placed = camera
            .mla
            .ok_or_else(|| LightFieldError::param("camera", "has no microlens array"))?;
        let mla = placed.mla;
        if white.width != camera.sensor.width_px as usize
            || white.height != camera.sensor.height_px as usize
        {
            return Err(LightFieldError::shape(
                "white image",
                format!(
                    "{} × {} px, the camera's sensor is {} × {}",
                    white.width, white.height, camera.sensor.width_px, camera.sensor.height_px
                ),
            ));
        }
        let white = white.luminance();
        let k = crate::camera::raygen::mic_magnification(camera).unwrap_or(1.0);
        let pitch_px = mla.d_ml_mm * k / camera.sensor.s_px_mm;
        let radius_px = 0.5 * pitch_px;
        let mut images = Vec::new();
        let mut index = vec![usize::MAX; mla.len()];
        for j in 0..mla.count_y {
            for i in 0..mla.count_x {
                let mic = mic_position_mm(camera, i, j).expect("MLA present");
                let mut c = sensor_to_px(camera, mic.x, mic.y);
                let inside = c[0] - radius_px >= -0.5
                    && c[1] - radius_px >= -0.5
                    && c[0] + radius_px <= white.width as f64 - 0.5
                    && c[1] + radius_px <= white.height as f64 - 0.5;
                if !inside {
                    continue;
                }
                for _ in 0..2 {
                    if let Some(n) = centroid(&white, c, 0.4 * pitch_px) {
                        c = n;
                    }
                }
                index[(j * mla.count_x + i) as usize] = images.len();
                let (lx, ly) = mla.centre_mm(i, j);
                images.push(MicroImage {
                    ij: (i, j),
                    lens_mm: [lx, ly],
                    centre_px: c,
                    lens_type: mla.lens_type(i, j) as u8,
                });
            }
        }
        if images.len() < 2 {
            return Err(LightFieldError::shape(
                "white image",
                format!("only {} whole micro-image(s) on the sensor", images.len()),
            ));
        }
        let mut lens_types_from_white = false;
        let mut lens_type_agreement = 1.0;
        if let Some(types) = estimate_lens_types(camera, &white, &images, radius_px) {
            let same = images
                .iter()
                .zip(&types)
                .filter(|(m, t)| m.lens_type == **t)
                .count();
            lens_type_agreement = same as f64 / images.len() as f64;
            for (m, t) in images.iter_mut().zip(types) {
                m.lens_type = t;
            }
            lens_types_from_white = true;
        }
        Ok(MicroImages {
            images,
            index,
            count: (mla.count_x, mla.count_y),
            pitch_px,
            radius_px,
            lens_types_from_white,
            lens_type_agreement,
        })
    }

    /// The micro-image of lattice index (i, j), if on the sensor.
    pub fn get(&self, i: i64, j: i64) -> Option<&MicroImage> {
        if i < 0 || j < 0 || i >= i64::from(self.count.0) || j >= i64::from(self.count.1) {
            return None;
        }
        let k = self.index[(j * i64::from(self.count.0) + i) as usize];
        self.images.get(k)
    }
}

/// Edge sharpness of the white micro-image at `c`: mean squared central-difference gradient over
/// the disc of radius `r`, over the squared mean brightness of its core (radius r / 2).
fn edge_sharpness(white: &PlanarImage, c: [f64; 2], r: f64) -> Option<f64> {
    let w = white.width;
    let at = |x: usize, y: usize| f64::from(white.data[y * w + x]);
    let (x0, x1) = (
        (c[0] - r).floor().max(1.0) as usize,
        (c[0] + r).ceil() as usize,
    );
    let (y0, y1) = (
        (c[1] - r).floor().max(1.0) as usize,
        (c[1] + r).ceil() as usize,
    );
    let (mut g2, mut n, mut core, mut nc) = (0.0, 0usize, 0.0, 0usize);
    for y in y0..=y1.min(white.height - 2) {
        for x in x0..=x1.min(w - 2) {
            let d2 = (x as f64 - c[0]).powi(2) + (y as f64 - c[1]).powi(2);
            if d2 > r * r {
                continue;
            }
            let gx = 0.5 * (at(x + 1, y) - at(x - 1, y));
            let gy = 0.5 * (at(x, y + 1) - at(x, y - 1));
            g2 += gx * gx + gy * gy;
            n += 1;
            if d2 <= 0.25 * r * r {
                core += at(x, y);
                nc += 1;
            }
        }
    }
    let core = core / nc.max(1) as f64;
    (n > 0 && core > 0.0).then(|| g2 / n as f64 / (core * core))
}

/// Lens types from the white image (module docs); `None` for single-type arrays, non-FPC cameras
/// or types the white image cannot tell apart.
fn estimate_lens_types(
    camera: &Camera,
    white: &PlanarImage,
    images: &[MicroImage],
    radius_px: f64,
) -> Option<Vec<u8>> {
    let g = crate::camera::fpc::FpcGeometry::of(camera).ok()?;
    let k = g.lens_types;
    if k < 2 {
        return None;
    }
    // Predicted rim blur of each type (relative units): D · |B − b_t| / b_t.
    let blur: Vec<f64> = (0..k)
        .map(|t| {
            let b_t = 1.0 / (1.0 / g.f_m_types_mm[t] - 1.0 / g.a_xp_mm);
            ((g.b_mm - b_t) / b_t).abs()
        })
        .collect();
    let mut by_blur: Vec<usize> = (0..k).collect();
    by_blur.sort_by(|&a, &b| blur[a].total_cmp(&blur[b]));
    for w in by_blur.windows(2) {
        if blur[w[1]] < 1.1 * blur[w[0]] {
            return None;
        }
    }
    let sharp: Vec<f64> = images
        .iter()
        .map(|m| edge_sharpness(white, m.centre_px, radius_px).map(f64::ln))
        .collect::<Option<_>>()?;
    // 1-D k-means, centres started at the quantiles.
    let mut sorted = sharp.clone();
    sorted.sort_by(f64::total_cmp);
    let mut centres: Vec<f64> = (0..k)
        .map(|c| sorted[((2 * c + 1) * sorted.len()) / (2 * k)])
        .collect();
    let mut label = vec![0usize; sharp.len()];
    for _ in 0..50 {
        for (l, v) in label.iter_mut().zip(&sharp) {
            *l = (0..k)
                .min_by(|&a, &b| (v - centres[a]).abs().total_cmp(&(v - centres[b]).abs()))
                .unwrap_or(0);
        }
        let mut moved = false;
        for (c, centre) in centres.iter_mut().enumerate() {
            let members: Vec<f64> = sharp
                .iter()
                .zip(&label)
                .filter(|(_, l)| **l == c)
                .map(|(v, _)| *v)
                .collect();
            if members.is_empty() {
                continue;
            }
            let m = members.iter().sum::<f64>() / members.len() as f64;
            moved |= (m - *centre).abs() > 1e-12;
            *centre = m;
        }
        if !moved {
            break;
        }
    }
    // Clusters from sharpest to bluntest ↔ types from least to most predicted blur.
    let mut by_sharpness: Vec<usize> = (0..k).collect();
    by_sharpness.sort_by(|&a, &b| centres[b].total_cmp(&centres[a]));
    let mut type_of_cluster = vec![0u8; k];
    for (rank, &c) in by_sharpness.iter().enumerate() {
        type_of_cluster[c] = by_blur[rank] as u8;
    }
    Some(label.iter().map(|&c| type_of_cluster[c]).collect())
}
