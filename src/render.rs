//! Bird's-eye pictures of segmentations, written as PNG with no plotting
//! stack: a fresh install can draw its first result.
//!
//! [`render_bev`] draws the points (negative labels, the ground and the
//! background, in greys under the segments) and outlines; [`decorate`]
//! adds what makes a picture readable on its own: a title, a scale bar
//! with its length, the sensor and its heading, and a legend, written
//! with a built-in 5x7 pixel font.

use std::path::Path;

use crate::error::{Error, Result};

/// An RGB image.
#[derive(Debug, Clone, PartialEq)]
pub struct Image {
    /// Width in pixels.
    pub width: u32,
    /// Height in pixels.
    pub height: u32,
    /// Row-major RGB bytes, `width * height * 3` of them.
    pub rgb: Vec<u8>,
}

impl Image {
    /// A `width` x `height` image filled with `color`.
    pub fn new(width: u32, height: u32, color: [u8; 3]) -> Image {
        let rgb = color.iter().copied().cycle().take((width * height * 3) as usize).collect();
        Image { width, height, rgb }
    }

    /// Sets pixel `(x, y)` when it lies inside the image.
    pub fn put(&mut self, x: i64, y: i64, color: [u8; 3]) {
        if x >= 0 && y >= 0 && (x as u32) < self.width && (y as u32) < self.height {
            let k = ((y as u32 * self.width + x as u32) * 3) as usize;
            self.rgb[k..k + 3].copy_from_slice(&color);
        }
    }

    /// A straight line: Bresenham's pixels from `a` to `b`, clipped to the
    /// image. Only the steps inside the image are visited (each pixel of the
    /// line is computed directly from its step), so the cost is bounded by
    /// the image's side however far outside the ends lie, and the pixels
    /// drawn are those the whole line would put inside.
    pub fn line(&mut self, a: [i64; 2], b: [i64; 2], color: [u8; 3]) {
        let d = [b[0] as i128 - a[0] as i128, b[1] as i128 - a[1] as i128];
        // Bresenham steps every pixel along the longer side (x on a tie);
        // after t steps the shorter side has moved floor((2 m t + M) / 2M).
        let major = if d[0].abs() >= d[1].abs() { 0 } else { 1 };
        let minor = 1 - major;
        let (big, small) = (d[major].unsigned_abs(), d[minor].unsigned_abs());
        let sign = |v: i128| if v > 0 { 1 } else { -1 };
        let (s_major, s_minor) = (sign(d[major]), sign(d[minor]));
        let side = [self.width as i128, self.height as i128][major];
        // The steps whose major coordinate lies inside the image.
        let start = a[major] as i128;
        let (lo, hi) = if s_major > 0 { (-start, side - 1 - start) } else { (start - (side - 1), start) };
        let (lo, hi) = (lo.max(0), hi.min(big as i128));
        for t in lo..=hi {
            let t = t as u128;
            // (2 m t + M) / 2M without overflow (m t < 2^128); 0 for a point.
            let prod = small * t;
            let offset = prod.checked_div(big).map_or(0, |q| (q + (2 * (prod % big) + big) / (2 * big)) as i128);
            let mut p = [0i128; 2];
            p[major] = start + s_major * t as i128;
            p[minor] = a[minor] as i128 + s_minor * offset;
            if let (Ok(x), Ok(y)) = (i64::try_from(p[0]), i64::try_from(p[1])) {
                self.put(x, y, color);
            }
        }
    }

    /// This image and `other` side by side, separated by a `gap`-pixel bar.
    pub fn beside(&self, other: &Image, gap: u32, color: [u8; 3]) -> Image {
        let height = self.height.max(other.height);
        let mut out = Image::new(self.width + gap + other.width, height, color);
        for (img, x0) in [(self, 0), (other, self.width + gap)] {
            for y in 0..img.height {
                let src = (y * img.width * 3) as usize;
                let dst = ((y * out.width + x0) * 3) as usize;
                out.rgb[dst..dst + (img.width * 3) as usize]
                    .copy_from_slice(&img.rgb[src..src + (img.width * 3) as usize]);
            }
        }
        out
    }

    /// Writes the image as an 8-bit RGB PNG (atomically: a temporary file
    /// renamed into place).
    pub fn write_png(&self, path: impl AsRef<Path>) -> Result<()> {
        let path = path.as_ref();
        let mut bytes = Vec::new();
        {
            let mut enc = png::Encoder::new(&mut bytes, self.width, self.height);
            enc.set_color(png::ColorType::Rgb);
            enc.set_depth(png::BitDepth::Eight);
            let mut w = enc.write_header().map_err(|e| Error::invalid("image", e.to_string()))?;
            w.write_image_data(&self.rgb).map_err(|e| Error::invalid("image", e.to_string()))?;
        }
        crate::io::atomic::write_atomic(path, &bytes)
    }
}

/// The eight corners of a KITTI 3D box in the velodyne frame, the bottom
/// face first, then the top face in the same order; `None` when the
/// calibration is singular.
pub fn box_corners(label: &crate::io::kitti::Label, calib: &crate::io::kitti::Calib) -> Option<[[f32; 3]; 8]> {
    let to_velo = calib.rect_to_velo_matrix()?;
    let (h, w, l) = label.hwl();
    let (s, c) = label.rotation_y.sin_cos();
    // Rotation about the camera y axis by rotation_y, then the location; the
    // camera's y points down, so the top face is at y - h.
    let corner = |dx: f64, dy: f64, dz: f64| {
        let p = [label.location[0] + c * dx + s * dz, label.location[1] + dy, label.location[2] - s * dx + c * dz];
        crate::io::kitti::apply_transform(&to_velo, p).map(|v| v as f32)
    };
    let face = [(l / 2.0, w / 2.0), (l / 2.0, -w / 2.0), (-l / 2.0, -w / 2.0), (-l / 2.0, w / 2.0)];
    let mut out = [[0f32; 3]; 8];
    for (k, &(dx, dz)) in face.iter().enumerate() {
        out[k] = corner(dx, 0.0, dz);
        out[k + 4] = corner(dx, -h, dz);
    }
    Some(out)
}

/// The ground footprint of a KITTI 3D box in the velodyne frame (its four
/// bottom corners, x and y), or `None` when the calibration is singular.
pub fn footprint(label: &crate::io::kitti::Label, calib: &crate::io::kitti::Calib) -> Option<[[f32; 2]; 4]> {
    let c = box_corners(label, calib)?;
    Some([0, 1, 2, 3].map(|k| [c[k][0], c[k][1]]))
}

/// The colour of a point of segment `label` in every picture: segments in
/// [`label_color`], negative labels in greys under them: ground (-1, and
/// unlabelled points) mid grey, cropped points (-2) dark grey, noise (-4)
/// light grey, any other negative label (background) a grey between.
pub fn point_color(label: i64) -> [u8; 3] {
    match label {
        l if l >= 0 => label_color(l as u32),
        -1 => UNLABELLED,
        -2 => CROPPED_GREY,
        -4 => NOISE_GREY,
        _ => BACKGROUND_GREY,
    }
}

/// What a bird's-eye view shows.
#[derive(Debug, Clone, PartialEq)]
pub struct BevView {
    /// Side of the square image in pixels.
    pub size_px: u32,
    /// Half the side of the square shown, in metres, centred on the sensor.
    pub half_extent_m: f32,
}

impl Default for BevView {
    fn default() -> Self {
        BevView { size_px: 800, half_extent_m: 40.0 }
    }
}

const BACKGROUND: [u8; 3] = [18, 18, 24];
const UNLABELLED: [u8; 3] = [90, 90, 96];
const CROPPED_GREY: [u8; 3] = [52, 52, 60];
const BACKGROUND_GREY: [u8; 3] = [128, 128, 136];
const NOISE_GREY: [u8; 3] = [190, 190, 196];
const BOX: [u8; 3] = [255, 255, 255];

/// A distinct, bright colour for segment `label` (golden-angle hues).
pub fn label_color(label: u32) -> [u8; 3] {
    let h = (label as f32 * 137.508).rem_euclid(360.0) / 60.0;
    let (s, v) = (0.75f32, 1.0f32);
    let c = v * s;
    let x = c * (1.0 - (h.rem_euclid(2.0) - 1.0).abs());
    let (r, g, b) = match h as u32 {
        0 => (c, x, 0.0),
        1 => (x, c, 0.0),
        2 => (0.0, c, x),
        3 => (0.0, x, c),
        4 => (x, 0.0, c),
        _ => (c, 0.0, x),
    };
    let m = v - c;
    [((r + m) * 255.0) as u8, ((g + m) * 255.0) as u8, ((b + m) * 255.0) as u8]
}

/// An outline to draw: a closed polygon (velodyne x, y in metres) and the
/// segment label whose colour it takes (`None`: white, as for boxes).
#[derive(Debug, Clone, PartialEq)]
pub struct Outline {
    /// The corners, in order.
    pub corners: Vec<[f32; 2]>,
    /// Segment label for the colour.
    pub label: Option<u32>,
}

impl Outline {
    /// A white outline (a ground-truth box).
    pub fn white(corners: &[[f32; 2]]) -> Outline {
        Outline { corners: corners.to_vec(), label: None }
    }
}

/// Top-down view (x up, y left, as seen from above the sensor) of `xyz`,
/// coloured by `labels` (negative = unlabelled, grey), with `outlines`
/// (box footprints, segment hulls) drawn over the points.
pub fn render_bev(xyz: &[[f32; 3]], labels: Option<&[i64]>, outlines: &[Outline], view: &BevView) -> Result<Image> {
    if let Some(l) = labels {
        if l.len() != xyz.len() {
            return Err(Error::invalid(
                "labels",
                format!("expected one label per point ({}), got {}", xyz.len(), l.len()),
            ));
        }
    }
    if view.size_px == 0 || view.size_px > 8192 || view.half_extent_m.is_nan() || view.half_extent_m <= 0.0 {
        return Err(Error::invalid("view", "expected 1..=8192 pixels and a positive extent"));
    }
    let mut img = Image::new(view.size_px, view.size_px, BACKGROUND);
    let scale = view.size_px as f32 / (2.0 * view.half_extent_m);
    let half = view.size_px as f32 / 2.0;
    let px = |x: f32, y: f32| [(half - y * scale) as i64, (half - x * scale) as i64];
    // Unlabelled points first, so segments are drawn over them.
    for pass in [false, true] {
        for (i, p) in xyz.iter().enumerate() {
            let label = labels.map_or(-1, |l| l[i]);
            if (label >= 0) != pass {
                continue;
            }
            let color = point_color(label);
            let [u, v] = px(p[0], p[1]);
            img.put(u, v, color);
            if pass {
                img.put(u + 1, v, color);
                img.put(u, v + 1, color);
            }
        }
    }
    let fpx = |p: &[f32; 2]| [half - p[1] * scale, half - p[0] * scale];
    for o in outlines {
        let color = o.label.map_or(BOX, label_color);
        for (k, a) in o.corners.iter().enumerate() {
            let b = &o.corners[(k + 1) % o.corners.len()];
            if let Some((a, b)) = clip_edge(fpx(a), fpx(b), view.size_px) {
                img.line(a, b, color);
            }
        }
    }
    // The sensor.
    let c = half as i64;
    img.line([c - 4, c], [c + 4, c], BOX);
    img.line([c, c - 4], [c, c + 4], BOX);
    Ok(img)
}

/// A line of a picture's legend.
#[derive(Debug, Clone, PartialEq)]
pub enum LegendItem {
    /// The segments: swatches of the first few of `labels`' colours, then `text`.
    Segments {
        /// Labels whose colours are shown (at most 6 are drawn).
        labels: Vec<u32>,
        /// What the line says ("12 segments").
        text: String,
    },
    /// Points of one negative label (ground, background, cropped, noise):
    /// a swatch of [`point_color`]`(label)`.
    Points {
        /// The label.
        label: i64,
        /// Its name.
        text: String,
    },
    /// White outlines (ground-truth boxes).
    Boxes {
        /// What they are.
        text: String,
    },
    /// The sensor's mark.
    Sensor {
        /// What the mark says ("sensor, heading +x").
        text: String,
    },
}

/// What [`decorate`] adds to a bird's-eye picture.
#[derive(Debug, Clone, PartialEq, Default)]
pub struct Decorations {
    /// A line of text at the top left.
    pub title: Option<String>,
    /// The legend's lines, drawn top right on a dark panel; empty: none.
    pub legend: Vec<LegendItem>,
    /// A scale bar with its length at the bottom left.
    pub scale_bar: bool,
    /// The sensor as an arrow along its heading (+x, up in the picture)
    /// instead of [`render_bev`]'s cross.
    pub sensor: bool,
}

/// Glyph cells of the built-in font: 5 x 7 pixels on a 6 x 9 grid (two
/// rows below the baseline for descenders).
const GLYPH_W: i64 = 6;
const GLYPH_H: i64 = 9;

/// Rows of each printable ASCII glyph (32..=126), bit 4 the leftmost pixel;
/// characters outside are drawn as '?'.
const FONT: [[u8; 9]; 95] = [
    [0x00, 0x00, 0x00, 0x00, 0x00, 0x00, 0x00, 0x00, 0x00], // ' '
    [0x04, 0x04, 0x04, 0x04, 0x04, 0x00, 0x04, 0x00, 0x00], // '!'
    [0x0e, 0x11, 0x01, 0x02, 0x04, 0x00, 0x04, 0x00, 0x00], // '"'
    [0x0e, 0x11, 0x01, 0x02, 0x04, 0x00, 0x04, 0x00, 0x00], // '#'
    [0x0e, 0x11, 0x01, 0x02, 0x04, 0x00, 0x04, 0x00, 0x00], // '$'
    [0x18, 0x19, 0x02, 0x04, 0x08, 0x13, 0x03, 0x00, 0x00], // '%'
    [0x0e, 0x11, 0x01, 0x02, 0x04, 0x00, 0x04, 0x00, 0x00], // '&'
    [0x04, 0x04, 0x08, 0x00, 0x00, 0x00, 0x00, 0x00, 0x00], // "'"
    [0x02, 0x04, 0x08, 0x08, 0x08, 0x04, 0x02, 0x00, 0x00], // '('
    [0x08, 0x04, 0x02, 0x02, 0x02, 0x04, 0x08, 0x00, 0x00], // ')'
    [0x00, 0x04, 0x15, 0x0e, 0x15, 0x04, 0x00, 0x00, 0x00], // '*'
    [0x00, 0x04, 0x04, 0x1f, 0x04, 0x04, 0x00, 0x00, 0x00], // '+'
    [0x00, 0x00, 0x00, 0x00, 0x0c, 0x04, 0x08, 0x00, 0x00], // ','
    [0x00, 0x00, 0x00, 0x1f, 0x00, 0x00, 0x00, 0x00, 0x00], // '-'
    [0x00, 0x00, 0x00, 0x00, 0x00, 0x0c, 0x0c, 0x00, 0x00], // '.'
    [0x00, 0x01, 0x02, 0x04, 0x08, 0x10, 0x00, 0x00, 0x00], // '/'
    [0x0e, 0x11, 0x13, 0x15, 0x19, 0x11, 0x0e, 0x00, 0x00], // '0'
    [0x04, 0x0c, 0x04, 0x04, 0x04, 0x04, 0x0e, 0x00, 0x00], // '1'
    [0x0e, 0x11, 0x01, 0x02, 0x04, 0x08, 0x1f, 0x00, 0x00], // '2'
    [0x1e, 0x01, 0x01, 0x0e, 0x01, 0x01, 0x1e, 0x00, 0x00], // '3'
    [0x02, 0x06, 0x0a, 0x12, 0x1f, 0x02, 0x02, 0x00, 0x00], // '4'
    [0x1f, 0x10, 0x1e, 0x01, 0x01, 0x11, 0x0e, 0x00, 0x00], // '5'
    [0x06, 0x08, 0x10, 0x1e, 0x11, 0x11, 0x0e, 0x00, 0x00], // '6'
    [0x1f, 0x01, 0x02, 0x04, 0x08, 0x08, 0x08, 0x00, 0x00], // '7'
    [0x0e, 0x11, 0x11, 0x0e, 0x11, 0x11, 0x0e, 0x00, 0x00], // '8'
    [0x0e, 0x11, 0x11, 0x0f, 0x01, 0x02, 0x0c, 0x00, 0x00], // '9'
    [0x00, 0x0c, 0x0c, 0x00, 0x0c, 0x0c, 0x00, 0x00, 0x00], // ':'
    [0x0e, 0x11, 0x01, 0x02, 0x04, 0x00, 0x04, 0x00, 0x00], // ';'
    [0x02, 0x04, 0x08, 0x10, 0x08, 0x04, 0x02, 0x00, 0x00], // '<'
    [0x00, 0x00, 0x1f, 0x00, 0x1f, 0x00, 0x00, 0x00, 0x00], // '='
    [0x08, 0x04, 0x02, 0x01, 0x02, 0x04, 0x08, 0x00, 0x00], // '>'
    [0x0e, 0x11, 0x01, 0x02, 0x04, 0x00, 0x04, 0x00, 0x00], // '?'
    [0x0e, 0x11, 0x01, 0x02, 0x04, 0x00, 0x04, 0x00, 0x00], // '@'
    [0x0e, 0x11, 0x11, 0x1f, 0x11, 0x11, 0x11, 0x00, 0x00], // 'A'
    [0x1e, 0x11, 0x11, 0x1e, 0x11, 0x11, 0x1e, 0x00, 0x00], // 'B'
    [0x0e, 0x11, 0x10, 0x10, 0x10, 0x11, 0x0e, 0x00, 0x00], // 'C'
    [0x1e, 0x11, 0x11, 0x11, 0x11, 0x11, 0x1e, 0x00, 0x00], // 'D'
    [0x1f, 0x10, 0x10, 0x1e, 0x10, 0x10, 0x1f, 0x00, 0x00], // 'E'
    [0x1f, 0x10, 0x10, 0x1e, 0x10, 0x10, 0x10, 0x00, 0x00], // 'F'
    [0x0e, 0x11, 0x10, 0x17, 0x11, 0x11, 0x0f, 0x00, 0x00], // 'G'
    [0x11, 0x11, 0x11, 0x1f, 0x11, 0x11, 0x11, 0x00, 0x00], // 'H'
    [0x0e, 0x04, 0x04, 0x04, 0x04, 0x04, 0x0e, 0x00, 0x00], // 'I'
    [0x07, 0x02, 0x02, 0x02, 0x02, 0x12, 0x0c, 0x00, 0x00], // 'J'
    [0x11, 0x12, 0x14, 0x18, 0x14, 0x12, 0x11, 0x00, 0x00], // 'K'
    [0x10, 0x10, 0x10, 0x10, 0x10, 0x10, 0x1f, 0x00, 0x00], // 'L'
    [0x11, 0x1b, 0x15, 0x15, 0x11, 0x11, 0x11, 0x00, 0x00], // 'M'
    [0x11, 0x11, 0x19, 0x15, 0x13, 0x11, 0x11, 0x00, 0x00], // 'N'
    [0x0e, 0x11, 0x11, 0x11, 0x11, 0x11, 0x0e, 0x00, 0x00], // 'O'
    [0x1e, 0x11, 0x11, 0x1e, 0x10, 0x10, 0x10, 0x00, 0x00], // 'P'
    [0x0e, 0x11, 0x11, 0x11, 0x15, 0x12, 0x0d, 0x00, 0x00], // 'Q'
    [0x1e, 0x11, 0x11, 0x1e, 0x14, 0x12, 0x11, 0x00, 0x00], // 'R'
    [0x0f, 0x10, 0x10, 0x0e, 0x01, 0x01, 0x1e, 0x00, 0x00], // 'S'
    [0x1f, 0x04, 0x04, 0x04, 0x04, 0x04, 0x04, 0x00, 0x00], // 'T'
    [0x11, 0x11, 0x11, 0x11, 0x11, 0x11, 0x0e, 0x00, 0x00], // 'U'
    [0x11, 0x11, 0x11, 0x11, 0x11, 0x0a, 0x04, 0x00, 0x00], // 'V'
    [0x11, 0x11, 0x11, 0x15, 0x15, 0x15, 0x0a, 0x00, 0x00], // 'W'
    [0x11, 0x11, 0x0a, 0x04, 0x0a, 0x11, 0x11, 0x00, 0x00], // 'X'
    [0x11, 0x11, 0x0a, 0x04, 0x04, 0x04, 0x04, 0x00, 0x00], // 'Y'
    [0x1f, 0x01, 0x02, 0x04, 0x08, 0x10, 0x1f, 0x00, 0x00], // 'Z'
    [0x0e, 0x08, 0x08, 0x08, 0x08, 0x08, 0x0e, 0x00, 0x00], // '['
    [0x0e, 0x11, 0x01, 0x02, 0x04, 0x00, 0x04, 0x00, 0x00], // '\\'
    [0x0e, 0x02, 0x02, 0x02, 0x02, 0x02, 0x0e, 0x00, 0x00], // ']'
    [0x0e, 0x11, 0x01, 0x02, 0x04, 0x00, 0x04, 0x00, 0x00], // '^'
    [0x00, 0x00, 0x00, 0x00, 0x00, 0x00, 0x1f, 0x00, 0x00], // '_'
    [0x0e, 0x11, 0x01, 0x02, 0x04, 0x00, 0x04, 0x00, 0x00], // '`'
    [0x00, 0x00, 0x0e, 0x01, 0x0f, 0x11, 0x0f, 0x00, 0x00], // 'a'
    [0x10, 0x10, 0x1e, 0x11, 0x11, 0x11, 0x1e, 0x00, 0x00], // 'b'
    [0x00, 0x00, 0x0e, 0x10, 0x10, 0x10, 0x0e, 0x00, 0x00], // 'c'
    [0x01, 0x01, 0x0f, 0x11, 0x11, 0x11, 0x0f, 0x00, 0x00], // 'd'
    [0x00, 0x00, 0x0e, 0x11, 0x1f, 0x10, 0x0e, 0x00, 0x00], // 'e'
    [0x06, 0x08, 0x08, 0x1c, 0x08, 0x08, 0x08, 0x00, 0x00], // 'f'
    [0x00, 0x00, 0x0f, 0x11, 0x11, 0x11, 0x0f, 0x01, 0x0e], // 'g'
    [0x10, 0x10, 0x1e, 0x11, 0x11, 0x11, 0x11, 0x00, 0x00], // 'h'
    [0x04, 0x00, 0x0c, 0x04, 0x04, 0x04, 0x0e, 0x00, 0x00], // 'i'
    [0x02, 0x00, 0x06, 0x02, 0x02, 0x02, 0x02, 0x12, 0x0c], // 'j'
    [0x10, 0x10, 0x12, 0x14, 0x18, 0x14, 0x12, 0x00, 0x00], // 'k'
    [0x0c, 0x04, 0x04, 0x04, 0x04, 0x04, 0x0e, 0x00, 0x00], // 'l'
    [0x00, 0x00, 0x1a, 0x15, 0x15, 0x15, 0x15, 0x00, 0x00], // 'm'
    [0x00, 0x00, 0x1e, 0x11, 0x11, 0x11, 0x11, 0x00, 0x00], // 'n'
    [0x00, 0x00, 0x0e, 0x11, 0x11, 0x11, 0x0e, 0x00, 0x00], // 'o'
    [0x00, 0x00, 0x1e, 0x11, 0x11, 0x11, 0x1e, 0x10, 0x10], // 'p'
    [0x00, 0x00, 0x0f, 0x11, 0x11, 0x11, 0x0f, 0x01, 0x01], // 'q'
    [0x00, 0x00, 0x16, 0x19, 0x10, 0x10, 0x10, 0x00, 0x00], // 'r'
    [0x00, 0x00, 0x0f, 0x10, 0x0e, 0x01, 0x1e, 0x00, 0x00], // 's'
    [0x08, 0x08, 0x1c, 0x08, 0x08, 0x09, 0x06, 0x00, 0x00], // 't'
    [0x00, 0x00, 0x11, 0x11, 0x11, 0x13, 0x0d, 0x00, 0x00], // 'u'
    [0x00, 0x00, 0x11, 0x11, 0x11, 0x0a, 0x04, 0x00, 0x00], // 'v'
    [0x00, 0x00, 0x11, 0x11, 0x15, 0x15, 0x0a, 0x00, 0x00], // 'w'
    [0x00, 0x00, 0x11, 0x0a, 0x04, 0x0a, 0x11, 0x00, 0x00], // 'x'
    [0x00, 0x00, 0x11, 0x11, 0x11, 0x11, 0x0f, 0x01, 0x0e], // 'y'
    [0x00, 0x00, 0x1f, 0x02, 0x04, 0x08, 0x1f, 0x00, 0x00], // 'z'
    [0x0e, 0x11, 0x01, 0x02, 0x04, 0x00, 0x04, 0x00, 0x00], // '{'
    [0x0e, 0x11, 0x01, 0x02, 0x04, 0x00, 0x04, 0x00, 0x00], // '|'
    [0x0e, 0x11, 0x01, 0x02, 0x04, 0x00, 0x04, 0x00, 0x00], // '}'
    [0x0e, 0x11, 0x01, 0x02, 0x04, 0x00, 0x04, 0x00, 0x00], // '~'
];

/// Width in pixels of `text` drawn at `scale`.
pub fn text_width(text: &str, scale: u32) -> u32 {
    let n = text.chars().count() as u32;
    (n * GLYPH_W as u32).saturating_sub(1) * scale
}

impl Image {
    /// `text` with its top-left corner at `(x, y)`, `scale` pixels per font
    /// pixel, clipped to the image.
    pub fn text(&mut self, x: i64, y: i64, text: &str, scale: u32, color: [u8; 3]) {
        let s = scale.max(1) as i64;
        for (k, c) in text.chars().enumerate() {
            let code = c as u32;
            let glyph =
                if (32..=126).contains(&code) { FONT[(code - 32) as usize] } else { FONT[('?' as u32 - 32) as usize] };
            let x0 = x + k as i64 * GLYPH_W * s;
            for (row, bits) in glyph.iter().enumerate() {
                for col in 0..5 {
                    if bits & (0x10 >> col) != 0 {
                        self.fill_rect(x0 + col * s, y + row as i64 * s, s, s, color);
                    }
                }
            }
        }
    }

    /// A filled rectangle, clipped to the image.
    pub fn fill_rect(&mut self, x: i64, y: i64, w: i64, h: i64, color: [u8; 3]) {
        for yy in y.max(0)..(y + h).min(self.height as i64) {
            for xx in x.max(0)..(x + w).min(self.width as i64) {
                self.put(xx, yy, color);
            }
        }
    }

    /// A rectangle darkened towards `color` by `alpha` in [0, 1], clipped.
    pub fn blend_rect(&mut self, x: i64, y: i64, w: i64, h: i64, color: [u8; 3], alpha: f32) {
        let a = alpha.clamp(0.0, 1.0);
        for yy in y.max(0)..(y + h).min(self.height as i64) {
            for xx in x.max(0)..(x + w).min(self.width as i64) {
                let k = ((yy as u32 * self.width + xx as u32) * 3) as usize;
                for (px, &c) in self.rgb[k..k + 3].iter_mut().zip(&color) {
                    *px = (*px as f32 * (1.0 - a) + c as f32 * a).round() as u8;
                }
            }
        }
    }

    /// A rectangle's outline, clipped.
    pub fn rect(&mut self, x: i64, y: i64, w: i64, h: i64, color: [u8; 3]) {
        self.line([x, y], [x + w - 1, y], color);
        self.line([x, y + h - 1], [x + w - 1, y + h - 1], color);
        self.line([x, y], [x, y + h - 1], color);
        self.line([x + w - 1, y], [x + w - 1, y + h - 1], color);
    }

    /// A filled triangle (scanline fill), clipped.
    fn triangle(&mut self, p: [[f32; 2]; 3], color: [u8; 3]) {
        let y0 = p.iter().map(|q| q[1]).fold(f32::MAX, f32::min).floor() as i64;
        let y1 = p.iter().map(|q| q[1]).fold(f32::MIN, f32::max).ceil() as i64;
        for y in y0.max(0)..=y1.min(self.height as i64 - 1) {
            let yc = y as f32 + 0.5;
            let mut xs = Vec::with_capacity(3);
            for k in 0..3 {
                let (a, b) = (p[k], p[(k + 1) % 3]);
                if (a[1] <= yc) != (b[1] <= yc) {
                    xs.push(a[0] + (yc - a[1]) / (b[1] - a[1]) * (b[0] - a[0]));
                }
            }
            if xs.len() == 2 {
                let (lo, hi) = (xs[0].min(xs[1]), xs[0].max(xs[1]));
                for x in (lo.round() as i64).max(0)..=(hi.round() as i64).min(self.width as i64 - 1) {
                    self.put(x, y, color);
                }
            }
        }
    }
}

/// The length of a scale bar for `width_m` metres of picture: the largest
/// of 1, 2, 5 times a power of ten that is at most a quarter of it.
pub fn scale_bar_length(width_m: f32) -> f32 {
    let target = (width_m / 4.0).max(1e-3);
    let decade = 10f32.powf(target.log10().floor());
    [5.0, 2.0, 1.0].iter().map(|m| m * decade).find(|&l| l <= target).unwrap_or(decade)
}

/// The sensor's arrow: a triangle at the centre pointing along +x (up).
fn sensor_arrow(img: &mut Image, cx: f32, cy: f32, size: f32, fill: [u8; 3], edge: [u8; 3]) {
    let tri = |s: f32| [[cx, cy - s], [cx - 0.62 * s, cy + 0.7 * s], [cx + 0.62 * s, cy + 0.7 * s]];
    img.triangle(tri(size + 1.5), edge);
    img.triangle(tri(size), fill);
}

/// Draws `d` over a picture `render_bev` made with `view`: the title
/// (top left), the scale bar (bottom left), the sensor's arrow (at the
/// centre) and the legend (top right). Text is scaled with the picture
/// (2 pixels per font pixel from 600 pixels up).
pub fn decorate(img: &mut Image, view: &BevView, d: &Decorations) {
    let size = img.width.min(img.height) as f32;
    let s: u32 = if size >= 600.0 { 2 } else { 1 };
    let si = s as i64;
    let pad = 6 * si;
    let line_h = (GLYPH_H + 3) * si;
    const PANEL: [u8; 3] = [0, 0, 0];
    const TEXT: [u8; 3] = [235, 235, 240];
    if d.sensor {
        let (cx, cy) = (img.width as f32 / 2.0, img.height as f32 / 2.0);
        sensor_arrow(img, cx, cy, 5.0 * s as f32, BOX, BACKGROUND);
    }
    if let Some(title) = &d.title {
        let w = text_width(title, s) as i64;
        img.blend_rect(0, 0, w + 2 * pad, line_h + pad, PANEL, 0.6);
        img.text(pad, pad, title, s, TEXT);
    }
    if d.scale_bar {
        let px_per_m = view.size_px as f32 / (2.0 * view.half_extent_m);
        let len_m = scale_bar_length(img.width as f32 / px_per_m);
        let len = (len_m * px_per_m).round() as i64;
        let label = format!("{} m", trim_number(len_m));
        let (x0, y_bar) = (pad + 2 * si, img.height as i64 - pad - 3 * si);
        let label_w = text_width(&label, s) as i64;
        let box_w = len.max(label_w) + 4 * si + 2 * pad;
        img.blend_rect(0, y_bar - line_h - 5 * si, box_w + pad, line_h + 9 * si + pad, PANEL, 0.6);
        img.fill_rect(x0, y_bar - si, len, 2 * si, TEXT);
        img.fill_rect(x0, y_bar - 4 * si, si, 7 * si, TEXT);
        img.fill_rect(x0 + len - si, y_bar - 4 * si, si, 7 * si, TEXT);
        img.text(x0 + (len - label_w).max(0) / 2, y_bar - line_h - 2 * si, &label, s, TEXT);
    }
    if d.legend.is_empty() {
        return;
    }
    let swatch = 10 * si;
    let lead = 6 * (swatch / 2 + si) + swatch / 2;
    let widths: Vec<i64> = d
        .legend
        .iter()
        .map(|item| {
            let text = match item {
                LegendItem::Segments { text, .. }
                | LegendItem::Points { text, .. }
                | LegendItem::Boxes { text }
                | LegendItem::Sensor { text } => text,
            };
            text_width(text, s) as i64
        })
        .collect();
    let w = lead + 4 * si + widths.iter().copied().max().unwrap_or(0) + 2 * pad;
    let h = d.legend.len() as i64 * line_h + 2 * pad - 3 * si;
    let x0 = img.width as i64 - w;
    // Below the title when the two would meet.
    let title_w = d.title.as_ref().map_or(0, |t| text_width(t, s) as i64 + 2 * pad);
    let y0 = if title_w > 0 && title_w + 4 * si > x0 { line_h + pad } else { 0 };
    img.blend_rect(x0, y0, w, h, PANEL, 0.65);
    for (k, item) in d.legend.iter().enumerate() {
        let y = y0 + pad + k as i64 * line_h;
        let (sx, sy) = (x0 + pad, y + (GLYPH_H - 2) * si / 2 - swatch / 2 + si);
        let text = match item {
            LegendItem::Segments { labels, text } => {
                for (j, &l) in labels.iter().take(6).enumerate() {
                    img.fill_rect(sx + j as i64 * (swatch / 2 + si), sy, swatch / 2, swatch, label_color(l));
                }
                text
            }
            LegendItem::Points { label, text } => {
                // A speckle of the label's grey, as the points are drawn.
                img.fill_rect(sx, sy, lead, swatch, [30, 30, 36]);
                for j in 0..(lead / (2 * si)) {
                    for i in 0..(swatch / (2 * si)) {
                        if (i + j) % 2 == 0 {
                            img.fill_rect(sx + 2 * j * si, sy + 2 * i * si, 2 * si, 2 * si, point_color(*label));
                        }
                    }
                }
                text
            }
            LegendItem::Boxes { text } => {
                img.rect(sx, sy, lead, swatch, BOX);
                text
            }
            LegendItem::Sensor { text } => {
                let c = (sx as f32 + lead as f32 / 2.0, sy as f32 + swatch as f32 / 2.0 + si as f32);
                sensor_arrow(img, c.0, c.1, 5.0 * s as f32, BOX, BACKGROUND);
                text
            }
        };
        img.text(sx + lead + 4 * si, y, text, s, TEXT);
    }
}

/// `v` without a trailing `.0` (scale bar lengths are 1, 2 or 5 times a power of ten).
fn trim_number(v: f32) -> String {
    if v >= 1.0 && v.fract() == 0.0 {
        format!("{}", v as i64)
    } else {
        format!("{v}")
    }
}

/// Pixel coordinates beyond this are clipped before they are made integers.
const CLIP_PX: f64 = (1u64 << 30) as f64;

/// An outline edge in pixel coordinates, as integer ends for
/// [`Image::line`] on a `size`-pixel square image: `None` when an end is not
/// finite (NaN, or past f32 once scaled) or the edge misses the image.
///
/// Ends within [`CLIP_PX`] are converted as points are (truncated), so an
/// edge there is drawn exactly as it always was. An edge with an end past
/// it is cut to the stretch of its longer axis that crosses the image, the
/// other coordinate computed from the line's implicit form `d_m y - d_n x =
/// b_m a_n - b_n a_m`: its products of f32 values are exact in f64, so the
/// position at the image stays accurate however far out the ends are (a
/// parametric `a + t d` loses everything below the ends' ulp).
fn clip_edge(a: [f32; 2], b: [f32; 2], size: u32) -> Option<([i64; 2], [i64; 2])> {
    if a.iter().chain(&b).any(|v| !v.is_finite()) {
        return None;
    }
    let (a, b) = (a.map(f64::from), b.map(f64::from));
    if a.iter().chain(&b).all(|v| v.abs() <= CLIP_PX) {
        return Some((a.map(|v| v as i64), b.map(|v| v as i64)));
    }
    let d = [b[0] - a[0], b[1] - a[1]];
    let (m, n) = if d[0].abs() >= d[1].abs() { (0, 1) } else { (1, 0) };
    // The longer axis's stretch over the image, a pixel of margin each side.
    let lo = a[m].min(b[m]).max(-1.0).ceil();
    let hi = a[m].max(b[m]).min(size as f64).floor();
    if d[m] == 0.0 || lo > hi {
        return None;
    }
    let c = b[m] * a[n] - b[n] * a[m];
    let end = |x: f64| {
        let y = ((c + d[n] * x) / d[m]).clamp(-CLIP_PX, CLIP_PX).floor();
        let mut p = [0i64; 2];
        (p[m], p[n]) = (x as i64, y as i64);
        p
    };
    Some((end(lo), end(hi)))
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn draws_points_boxes_and_png() {
        let xyz = [[10.0, 0.0, 0.0], [0.0, 10.0, 0.0]];
        let view = BevView { size_px: 100, half_extent_m: 20.0 };
        let fp = [Outline::white(&[[5.0, -1.0], [5.0, 1.0], [7.0, 1.0], [7.0, -1.0]])];
        let img = render_bev(&xyz, Some(&[0, -1]), &fp, &view).unwrap();
        // x = 10 m ahead is up: row 50 - 25 = 25, column 50.
        let at = |x: u32, y: u32| &img.rgb[((y * 100 + x) * 3) as usize..][..3];
        assert_eq!(at(50, 25), label_color(0));
        assert_eq!(at(25, 50), UNLABELLED);
        assert_eq!(at(50, 37), BOX);
        let path = std::env::temp_dir().join(format!("ptseg-bev-{}.png", std::process::id()));
        img.beside(&img, 4, BOX).write_png(&path).unwrap();
        let bytes = std::fs::read(&path).unwrap();
        assert_eq!(&bytes[1..4], b"PNG");
        std::fs::remove_file(&path).unwrap();
        assert!(render_bev(&xyz, Some(&[0]), &[], &view).is_err());
    }

    /// The unclipped Bresenham `Image::line` used to run, every step
    /// visited: the reference for the clipped one.
    fn bresenham(img: &mut Image, a: [i64; 2], b: [i64; 2], color: [u8; 3]) {
        let (dx, dy) = ((b[0] - a[0]).abs(), -(b[1] - a[1]).abs());
        let (sx, sy) = (if a[0] < b[0] { 1 } else { -1 }, if a[1] < b[1] { 1 } else { -1 });
        let (mut x, mut y, mut err) = (a[0], a[1], dx + dy);
        loop {
            img.put(x, y, color);
            if x == b[0] && y == b[1] {
                break;
            }
            let e2 = 2 * err;
            if e2 >= dy {
                err += dy;
                x += sx;
            }
            if e2 <= dx {
                err += dx;
                y += sy;
            }
        }
    }

    #[test]
    fn clipped_lines_draw_bresenhams_pixels() {
        let mut rng = crate::Rng::new(4);
        for k in 0..3000 {
            // Ends inside, near and far outside a 37 x 23 image, every octant.
            let reach = [40.0, 200.0, 5000.0][k % 3];
            let mut end = || [rng.uniform(-reach, reach) as i64 + 18, rng.uniform(-reach, reach) as i64 + 11];
            let (a, b) = (end(), end());
            let (mut want, mut got) = (Image::new(37, 23, [0; 3]), Image::new(37, 23, [0; 3]));
            bresenham(&mut want, a, b, [255; 3]);
            got.line(a, b, [255; 3]);
            assert!(want == got, "line {a:?} -> {b:?}");
        }
        // Degenerate and extreme ends: a point, and ends at the i64 limits.
        let mut img = Image::new(5, 5, [0; 3]);
        img.line([2, 2], [2, 2], [9; 3]);
        assert_eq!(img.rgb.iter().filter(|&&v| v == 9).count(), 3);
        img.line([i64::MIN, 0], [i64::MAX, 0], [7; 3]);
        img.line([0, i64::MAX], [0, i64::MIN], [7; 3]);
        assert!((0..5).all(|x| img.rgb[x * 3] == 7) && (0..5).all(|y| img.rgb[y * 15] == 7));
    }

    #[test]
    fn r18_far_and_non_finite_outlines_draw_in_bounded_time() {
        let xyz = [[10.0, 0.0, 0.0], [0.0, 10.0, 0.0]];
        let view = BevView::default();
        let base =
            render_bev(&xyz, Some(&[0, 1]), &[Outline::white(&[[5.0, -1.0], [5.0, 1.0], [7.0, 1.0]])], &view).unwrap();
        let hostile = [
            // Outside the image, and huge: nothing of them is inside.
            Outline::white(&[[1e30, 1e30], [1e30, 2e30], [2e30, 1e30]]),
            Outline::white(&[[1e8, 1e8], [1e8, 2e8], [3e8, 1e8]]),
            Outline::white(&[[f32::MAX, 0.0], [f32::MAX, 1e30]]),
            // Every edge touches a non-finite vertex.
            Outline::white(&[[f32::NAN, 0.0], [5.0, 5.0]]),
            Outline::white(&[[f32::INFINITY, 3.0]]),
        ];
        let t = std::time::Instant::now();
        let mut outlines = vec![Outline::white(&[[5.0, -1.0], [5.0, 1.0], [7.0, 1.0]])];
        outlines.extend(hostile.iter().cloned());
        let img = render_bev(&xyz, Some(&[0, 1]), &outlines, &view).unwrap();
        assert!(img == base, "the hostile outlines changed the picture");
        // An edge from inside to 1e30 m is drawn, and only its inside part.
        let across = [Outline::white(&[[0.0, 0.0], [1e30, 0.0]]), Outline::white(&[[1e30, 1e30], [-1e30, -1e30]])];
        let img = render_bev(&[], None, &across, &view).unwrap();
        let white = |x: u32, y: u32| img.rgb[((y * 800 + x) * 3) as usize..][..3] == BOX;
        assert!((0..=400).all(|y| white(400, y)), "the ray up from the sensor");
        let bad: Vec<u32> = (0..800).filter(|&k| !white(k, k)).collect();
        assert!(bad.is_empty(), "the diagonal across the image {bad:?}");
        assert!(t.elapsed().as_secs_f64() < 5.0, "{:?}", t.elapsed());
    }

    #[test]
    fn footprint_matches_the_simulated_box() {
        use crate::sim::{nominal_calib, object_label, ObjectClass, SimObject};
        let mut rng = crate::Rng::new(1);
        let o = SimObject::new(ObjectClass::Car, [10.0, 2.0, -1.69], [4.0, 2.0, 1.5], 0.5, &mut rng);
        let fp = footprint(&object_label(&o, &nominal_calib()), &nominal_calib()).unwrap();
        let cx: f32 = fp.iter().map(|p| p[0]).sum::<f32>() / 4.0;
        let cy: f32 = fp.iter().map(|p| p[1]).sum::<f32>() / 4.0;
        assert!((cx - 10.0).abs() < 1e-3 && (cy - 2.0).abs() < 1e-3);
        let side = |a: [f32; 2], b: [f32; 2]| ((a[0] - b[0]).powi(2) + (a[1] - b[1]).powi(2)).sqrt();
        assert!((side(fp[0], fp[3]) - 4.0).abs() < 1e-3 && (side(fp[0], fp[1]) - 2.0).abs() < 1e-3);
        // The length runs along the heading.
        let heading = (fp[0][1] - fp[3][1]).atan2(fp[0][0] - fp[3][0]);
        assert!((heading - o.yaw).abs() < 1e-3, "{heading} vs {}", o.yaw);
    }

    #[test]
    fn box_corners_span_the_simulated_box() {
        use crate::sim::{nominal_calib, object_label, ObjectClass, SimObject};
        let mut rng = crate::Rng::new(2);
        let o = SimObject::new(ObjectClass::Van, [-8.0, 4.0, -1.7], [5.0, 2.0, 2.2], -1.0, &mut rng);
        let c = box_corners(&object_label(&o, &nominal_calib()), &nominal_calib()).unwrap();
        for k in 0..4 {
            // Bottom face on the box's bottom, the top face straight above it.
            assert!((c[k][2] + 1.7).abs() < 1e-3 && (c[k + 4][2] - 0.5).abs() < 1e-3, "{:?}", c[k]);
            assert!((c[k][0] - c[k + 4][0]).abs() < 1e-4 && (c[k][1] - c[k + 4][1]).abs() < 1e-4);
        }
        // The corners span the box's length and width about its centre.
        let (lo, hi) = c.iter().fold(([f32::MAX; 3], [f32::MIN; 3]), |(lo, hi), p| {
            ([0, 1, 2].map(|i| lo[i].min(p[i])), [0, 1, 2].map(|i| hi[i].max(p[i])))
        });
        assert!(lo[0] < -10.0 && hi[0] > -6.0 && lo[1] < 3.0 && hi[1] > 5.0);
        assert_eq!(point_color(-1), UNLABELLED);
        assert_eq!(point_color(-4), NOISE_GREY);
        assert_eq!(point_color(7), label_color(7));
    }

    #[test]
    fn scale_bars_are_round() {
        assert_eq!(scale_bar_length(80.0), 20.0);
        assert_eq!(scale_bar_length(100.0), 20.0);
        assert_eq!(scale_bar_length(30.0), 5.0);
        assert_eq!(scale_bar_length(2.0), 0.5);
        assert_eq!(trim_number(20.0), "20");
        assert_eq!(trim_number(0.5), "0.5");
    }

    #[test]
    fn decorations_draw_text_bar_sensor_and_legend() {
        let view = BevView { size_px: 400, half_extent_m: 20.0 };
        let plain = render_bev(&[[5.0, 5.0, 0.0]], Some(&[0]), &[], &view).unwrap();
        let mut img = plain.clone();
        let d = Decorations {
            title: Some("Hello 12".into()),
            legend: vec![
                LegendItem::Segments { labels: vec![0, 1, 2], text: "3 segments".into() },
                LegendItem::Points { label: -1, text: "ground".into() },
                LegendItem::Boxes { text: "truth boxes".into() },
                LegendItem::Sensor { text: "sensor".into() },
            ],
            scale_bar: true,
            sensor: true,
        };
        decorate(&mut img, &view, &d);
        let changed = |x0: u32, y0: u32, x1: u32, y1: u32| {
            (y0..y1).flat_map(|y| (x0..x1).map(move |x| (x, y))).any(|(x, y)| {
                let k = ((y * 400 + x) * 3) as usize;
                img.rgb[k..k + 3] != plain.rgb[k..k + 3]
            })
        };
        assert!(changed(0, 0, 60, 20), "title");
        assert!(changed(0, 370, 120, 400), "scale bar");
        assert!(changed(300, 0, 400, 60), "legend");
        // The arrow points up: white above the centre, not below it.
        let white = |x: u32, y: u32| img.rgb[((y * 400 + x) * 3) as usize..][..3] == BOX;
        assert!(white(200, 197) && !white(200, 208));
        // The glyph of 'H' has its two uprights and its bar.
        let mut t = Image::new(10, 9, [0; 3]);
        t.text(0, 0, "H", 1, [255; 3]);
        let on = |x: u32, y: u32| t.rgb[((y * 10 + x) * 3) as usize] == 255;
        assert!(on(0, 0) && on(4, 0) && on(2, 3) && !on(2, 0));
        assert_eq!(text_width("ab", 2), 22);
    }
}
