//! Grey images and the pixel operations ingestion needs: decoding (PNG/JPEG), bilinear
//! sampling, integral images for local mean and deviation in constant time, and binary
//! masks with connected components.

use crate::{Error, Result};
use std::path::Path;

/// Largest side of an image that is read, pixels (a page scanned at 1200 dpi is 14,000).
pub const MAX_SIDE: u32 = 20_000;
/// Most memory decoding one image may take, bytes.
pub const MAX_DECODE_BYTES: u64 = 768 << 20;

/// An 8-bit grey image, row-major, 0 black – 255 white.
#[derive(Clone, Debug, PartialEq)]
pub struct Gray {
    /// Width, pixels.
    pub width: usize,
    /// Height, pixels.
    pub height: usize,
    /// `width * height` grey levels.
    pub data: Vec<u8>,
}

impl Gray {
    /// A uniform image.
    pub fn new(width: usize, height: usize, level: u8) -> Self {
        Gray {
            width,
            height,
            data: vec![level; width * height],
        }
    }

    /// Decode a PNG or JPEG file (any colour type; converted to luminance).
    pub fn read(path: &Path) -> Result<Self> {
        let bytes = std::fs::read(path).map_err(|e| Error::io(path, e))?;
        Self::decode(&bytes).map_err(|m| Error::parse(path, 0, m))
    }

    /// Decode PNG or JPEG bytes. The decoder's limits refuse an image whose header
    /// declares more than [`MAX_SIDE`] pixels a side, or that would take more than
    /// [`MAX_DECODE_BYTES`] to decode, before any pixel is allocated: a few kilobytes of
    /// PNG can declare 100,000 × 100,000 pixels.
    pub fn decode(bytes: &[u8]) -> std::result::Result<Self, String> {
        let mut reader = image::ImageReader::new(std::io::Cursor::new(bytes))
            .with_guessed_format()
            .map_err(|e| format!("not a readable PNG or JPEG image: {e}"))?;
        let mut limits = image::Limits::default();
        limits.max_image_width = Some(MAX_SIDE);
        limits.max_image_height = Some(MAX_SIDE);
        limits.max_alloc = Some(MAX_DECODE_BYTES);
        reader.limits(limits);
        let img = reader.decode().map_err(|e| match e {
            image::ImageError::Limits(_) => format!(
                "the image is too large to read (at most {MAX_SIDE} pixels a side and {} MB decoded): {e}",
                MAX_DECODE_BYTES >> 20
            ),
            e => format!("not a readable PNG or JPEG image: {e}"),
        })?;
        let g = img.to_luma8();
        let (w, h) = g.dimensions();
        Ok(Gray {
            width: w as usize,
            height: h as usize,
            data: g.into_raw(),
        })
    }

    /// Encode as PNG.
    pub fn to_png(&self) -> Result<Vec<u8>> {
        let mut out = std::io::Cursor::new(Vec::new());
        image::GrayImage::from_raw(self.width as u32, self.height as u32, self.data.clone())
            .ok_or_else(|| Error::Invalid("image buffer has the wrong size".into()))?
            .write_to(&mut out, image::ImageFormat::Png)
            .map_err(|e| Error::Invalid(format!("cannot encode PNG: {e}")))?;
        Ok(out.into_inner())
    }

    /// Encode as JPEG at `quality` (1–100), as a camera or a scanner app saves a page.
    pub fn to_jpeg(&self, quality: u8) -> Result<Vec<u8>> {
        let mut out = Vec::new();
        let img =
            image::GrayImage::from_raw(self.width as u32, self.height as u32, self.data.clone())
                .ok_or_else(|| Error::Invalid("image buffer has the wrong size".into()))?;
        image::codecs::jpeg::JpegEncoder::new_with_quality(&mut out, quality.clamp(1, 100))
            .encode_image(&img)
            .map_err(|e| Error::Invalid(format!("JPEG encoding failed: {e}")))?;
        Ok(out)
    }

    /// The image shrunk so that its longer side is at most `max_side` pixels (each output
    /// pixel the mean of the input pixels it covers); unchanged when already that small.
    pub fn shrink_to(&self, max_side: usize) -> Gray {
        let long = self.width.max(self.height);
        if long <= max_side || max_side == 0 {
            return self.clone();
        }
        let k = long as f64 / max_side as f64;
        let (w, h) = (
            ((self.width as f64 / k).round() as usize).max(1),
            ((self.height as f64 / k).round() as usize).max(1),
        );
        let mut data = vec![0u8; w * h];
        for y in 0..h {
            let (y0, y1) = (
                (y as f64 * k) as usize,
                (((y + 1) as f64 * k) as usize).min(self.height),
            );
            for x in 0..w {
                let (x0, x1) = (
                    (x as f64 * k) as usize,
                    (((x + 1) as f64 * k) as usize).min(self.width),
                );
                let mut sum = 0u64;
                let mut n = 0u64;
                for yy in y0..y1.max(y0 + 1).min(self.height) {
                    for xx in x0..x1.max(x0 + 1).min(self.width) {
                        sum += u64::from(self.data[yy * self.width + xx]);
                        n += 1;
                    }
                }
                data[y * w + x] = (sum / n.max(1)) as u8;
            }
        }
        Gray {
            width: w,
            height: h,
            data,
        }
    }

    /// The level at integer coordinates (clamped to the image).
    pub fn at(&self, x: isize, y: isize) -> u8 {
        let x = x.clamp(0, self.width as isize - 1) as usize;
        let y = y.clamp(0, self.height as isize - 1) as usize;
        self.data[y * self.width + x]
    }

    /// Bilinear sample at pixel coordinates (pixel centres at integer + 0.5).
    pub fn sample(&self, x: f64, y: f64) -> f64 {
        let fx = x - 0.5;
        let fy = y - 0.5;
        let x0 = fx.floor();
        let y0 = fy.floor();
        let tx = fx - x0;
        let ty = fy - y0;
        let (x0, y0) = (x0 as isize, y0 as isize);
        let a = self.at(x0, y0) as f64;
        let b = self.at(x0 + 1, y0) as f64;
        let c = self.at(x0, y0 + 1) as f64;
        let d = self.at(x0 + 1, y0 + 1) as f64;
        (a * (1.0 - tx) + b * tx) * (1.0 - ty) + (c * (1.0 - tx) + d * tx) * ty
    }

    /// Shrink by an integer factor (box average).
    pub fn downsample(&self, f: usize) -> Gray {
        let f = f.max(1);
        let (w, h) = (self.width / f, self.height / f);
        let mut out = Gray::new(w.max(1), h.max(1), 255);
        for y in 0..h {
            for x in 0..w {
                let mut s = 0u32;
                for yy in 0..f {
                    let row = (y * f + yy) * self.width + x * f;
                    s += self.data[row..row + f]
                        .iter()
                        .map(|&v| v as u32)
                        .sum::<u32>();
                }
                out.data[y * w + x] = (s / (f * f) as u32) as u8;
            }
        }
        out
    }

    /// The `q`-quantile (0–1) of the grey levels, from a histogram.
    pub fn quantile(&self, q: f64) -> u8 {
        let mut hist = [0usize; 256];
        for &v in &self.data {
            hist[v as usize] += 1;
        }
        let target = (q.clamp(0.0, 1.0) * self.data.len() as f64) as usize;
        let mut acc = 0;
        for (v, &n) in hist.iter().enumerate() {
            acc += n;
            if acc > target {
                return v as u8;
            }
        }
        255
    }
}

/// Summed-area tables of an image and of its squares: the mean and standard deviation of
/// any axis-aligned window in constant time (for Sauvola thresholds).
#[derive(Clone, Debug)]
pub struct Integral {
    w: usize,
    h: usize,
    sum: Vec<u64>,
    sq: Vec<u64>,
}

impl Integral {
    /// Build the tables of an image.
    pub fn new(img: &Gray) -> Self {
        let (w, h) = (img.width, img.height);
        let mut sum = vec![0u64; (w + 1) * (h + 1)];
        let mut sq = vec![0u64; (w + 1) * (h + 1)];
        for y in 0..h {
            let mut rs = 0u64;
            let mut rq = 0u64;
            for x in 0..w {
                let v = img.data[y * w + x] as u64;
                rs += v;
                rq += v * v;
                let i = (y + 1) * (w + 1) + x + 1;
                sum[i] = sum[i - (w + 1)] + rs;
                sq[i] = sq[i - (w + 1)] + rq;
            }
        }
        Integral { w, h, sum, sq }
    }

    /// Mean over the window of half-size `r` around `(x, y)` (clipped to the image).
    pub fn mean(&self, x: isize, y: isize, r: isize) -> f64 {
        let x0 = (x - r).clamp(0, self.w as isize) as usize;
        let x1 = (x + r + 1).clamp(0, self.w as isize) as usize;
        let y0 = (y - r).clamp(0, self.h as isize) as usize;
        let y1 = (y + r + 1).clamp(0, self.h as isize) as usize;
        let n = ((x1 - x0) * (y1 - y0)).max(1) as f64;
        let at = |x: usize, y: usize| self.sum[y * (self.w + 1) + x];
        ((at(x1, y1) + at(x0, y0)) as f64 - (at(x0, y1) + at(x1, y0)) as f64) / n
    }

    /// Mean and standard deviation over the window of half-size `r` around `(x, y)`
    /// (clipped to the image).
    pub fn mean_std(&self, x: isize, y: isize, r: isize) -> (f64, f64) {
        let x0 = (x - r).clamp(0, self.w as isize) as usize;
        let x1 = (x + r + 1).clamp(0, self.w as isize) as usize;
        let y0 = (y - r).clamp(0, self.h as isize) as usize;
        let y1 = (y + r + 1).clamp(0, self.h as isize) as usize;
        let n = ((x1 - x0) * (y1 - y0)).max(1) as f64;
        let at = |t: &[u64], x: usize, y: usize| t[y * (self.w + 1) + x];
        let box_sum = |t: &[u64]| {
            (at(t, x1, y1) + at(t, x0, y0)) as f64 - (at(t, x0, y1) + at(t, x1, y0)) as f64
        };
        let m = box_sum(&self.sum) / n;
        let v = (box_sum(&self.sq) / n - m * m).max(0.0);
        (m, v.sqrt())
    }
}

/// A binary image (true = ink).
#[derive(Clone, Debug, PartialEq)]
pub struct Mask {
    /// Width, pixels.
    pub width: usize,
    /// Height, pixels.
    pub height: usize,
    /// `width * height` flags, row-major.
    pub data: Vec<bool>,
}

/// A connected component of a mask.
#[derive(Clone, Debug, PartialEq)]
pub struct Component {
    /// Its pixels, as indices into the mask.
    pub pixels: Vec<usize>,
    /// Bounding box: min x, min y, max x, max y (inclusive).
    pub bbox: (usize, usize, usize, usize),
}

impl Component {
    /// Number of pixels.
    pub fn area(&self) -> usize {
        self.pixels.len()
    }
}

impl Mask {
    /// An empty mask.
    pub fn new(width: usize, height: usize) -> Self {
        Mask {
            width,
            height,
            data: vec![false; width * height],
        }
    }

    /// The flag at `(x, y)`; false outside.
    pub fn get(&self, x: isize, y: isize) -> bool {
        x >= 0
            && y >= 0
            && (x as usize) < self.width
            && (y as usize) < self.height
            && self.data[y as usize * self.width + x as usize]
    }

    /// Number of set pixels.
    pub fn count(&self) -> usize {
        self.data.iter().filter(|&&b| b).count()
    }

    /// 8-connected components of the set pixels.
    pub fn components(&self) -> Vec<Component> {
        let (w, h) = (self.width, self.height);
        let mut seen = vec![false; w * h];
        let mut out = Vec::new();
        let mut stack = Vec::new();
        for start in 0..w * h {
            if !self.data[start] || seen[start] {
                continue;
            }
            seen[start] = true;
            stack.push(start);
            let mut pixels = Vec::new();
            let mut bbox = (usize::MAX, usize::MAX, 0, 0);
            while let Some(i) = stack.pop() {
                pixels.push(i);
                let (x, y) = (i % w, i / w);
                bbox = (bbox.0.min(x), bbox.1.min(y), bbox.2.max(x), bbox.3.max(y));
                for dy in -1isize..=1 {
                    for dx in -1isize..=1 {
                        let (nx, ny) = (x as isize + dx, y as isize + dy);
                        if self.get(nx, ny) {
                            let j = ny as usize * w + nx as usize;
                            if !seen[j] {
                                seen[j] = true;
                                stack.push(j);
                            }
                        }
                    }
                }
            }
            out.push(Component { pixels, bbox });
        }
        out
    }

    /// As a grey image (ink black on white), for debug output.
    pub fn to_gray(&self) -> Gray {
        Gray {
            width: self.width,
            height: self.height,
            data: self.data.iter().map(|&b| if b { 0 } else { 255 }).collect(),
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn integral_matches_direct_statistics() {
        let mut g = Gray::new(7, 5, 0);
        for (i, v) in g.data.iter_mut().enumerate() {
            *v = (i * 37 % 251) as u8;
        }
        let it = Integral::new(&g);
        let (m, s) = it.mean_std(3, 2, 1);
        let vals: Vec<f64> = (1..4)
            .flat_map(|y| (2..5).map(move |x| (x, y)))
            .map(|(x, y)| g.data[y * 7 + x] as f64)
            .collect();
        let mm = vals.iter().sum::<f64>() / 9.0;
        let ss = (vals.iter().map(|v| (v - mm).powi(2)).sum::<f64>() / 9.0).sqrt();
        assert!((m - mm).abs() < 1e-9 && (s - ss).abs() < 1e-9);
    }

    #[test]
    fn components_are_eight_connected() {
        let mut m = Mask::new(5, 5);
        for (x, y) in [(0, 0), (1, 1), (2, 2), (4, 0), (4, 4)] {
            m.data[y * 5 + x] = true;
        }
        let c = m.components();
        assert_eq!(c.len(), 3);
        assert_eq!(c.iter().map(|c| c.area()).max(), Some(3));
    }

    #[test]
    fn png_round_trip_and_bad_bytes() {
        let g = Gray::new(3, 2, 128);
        let back = Gray::decode(&g.to_png().unwrap()).unwrap();
        assert_eq!(back, g);
        assert!(Gray::decode(b"not an image").is_err());
    }
}
