//! Camera pixel formats and geometry (docs/protocols.md §1.5, §3.4, §4.2).

use crate::frame::CameraImage;

/// Width of the camera's pixel array (all e-puck sensors: 640 × 480).
pub const SENSOR_WIDTH: u16 = 640;
/// Height of the camera's pixel array.
pub const SENSOR_HEIGHT: u16 = 480;
/// Horizontal field of view of the whole 640-pixel array, in radians: 0.3 × 640 / 225
/// ≈ 0.853, chosen so that the paper's grid, `J,1,15,3,15` (225 sensor columns), spans
/// exactly the paper's 0.3 rad, and the direct simulator path and the wire path see the same
/// picture. Webots' `E-puck.proto` says 0.84 rad (1.6 % less); neither is checked against a
/// lens datasheet (docs/protocols.md §4.2, UNCONFIRMED).
pub const SENSOR_FOV_RAD: f32 = 0.3 * 640.0 / 225.0;

/// Camera mode byte: greyscale, one byte per pixel.
pub const MODE_GREY: u8 = 0;
/// Camera mode byte: RGB565 big-endian, two bytes per pixel.
pub const MODE_RGB565: u8 = 1;

/// The camera geometry the firmware is set to (`J,mode,width,height,zoom`).
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct CameraGeometry {
    /// [`MODE_GREY`] or [`MODE_RGB565`].
    pub mode: u8,
    /// Image width in pixels.
    pub width: u16,
    /// Image height in pixels.
    pub height: u16,
    /// Subsampling factor on the sensor.
    pub zoom: u16,
}

impl CameraGeometry {
    /// The firmware's start-up setting and its silent fallback: 40 × 40 RGB565, zoom 8 (§1.5).
    pub const DEFAULT: CameraGeometry = CameraGeometry {
        mode: MODE_RGB565,
        width: 40,
        height: 40,
        zoom: 8,
    };

    /// Bytes of pixel data in one image.
    pub const fn pixel_bytes(&self) -> usize {
        let px = self.width as usize * self.height as usize;
        if self.mode == MODE_GREY { px } else { 2 * px }
    }

    /// Horizontal field of view covered by this setting, in radians (linear in the sensor
    /// columns read: `width * zoom / 640 * SENSOR_FOV_RAD`).
    pub fn fov_rad(&self) -> f32 {
        f32::from(self.width) * f32::from(self.zoom) / f32::from(SENSOR_WIDTH) * SENSOR_FOV_RAD
    }
}

/// `15x3 RGB565 zoom 15`.
impl std::fmt::Display for CameraGeometry {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        let mode = match self.mode {
            MODE_GREY => "greyscale",
            MODE_RGB565 => "RGB565",
            _ => "mode?",
        };
        write!(
            f,
            "{}x{} {mode} zoom {}",
            self.width, self.height, self.zoom
        )
    }
}

impl Default for CameraGeometry {
    fn default() -> Self {
        Self::DEFAULT
    }
}

/// Grey level of an RGB565 pixel (integer luma, 0..=255).
pub fn grey_of_rgb565(p: u16) -> u8 {
    let [r, g, b] = CameraImage::rgb565_to_rgb888((p >> 8) as u8, p as u8);
    ((u32::from(r) * 77 + u32::from(g) * 150 + u32::from(b) * 29) >> 8) as u8
}

/// Append RGB565 pixels in the firmware's byte order (big-endian per pixel).
pub fn put_rgb565(dst: &mut Vec<u8>, pixels: &[u16]) {
    dst.reserve(pixels.len() * 2);
    for p in pixels {
        dst.extend_from_slice(&p.to_be_bytes());
    }
}

/// Decode wire pixels (`mode` as in the `-'I'` header) into an RGB888 image. `pixels` must
/// hold at least `width * height` (grey) or `2 * width * height` (RGB) bytes; missing pixels
/// decode as black.
pub fn decode_pixels(mode: u8, width: u16, height: u16, pixels: &[u8]) -> CameraImage {
    let n = usize::from(width) * usize::from(height);
    let mut rgb = Vec::with_capacity(n);
    if mode == MODE_GREY {
        rgb.extend(pixels.iter().take(n).map(|&g| [g, g, g]));
    } else {
        rgb.extend(
            pixels
                .chunks_exact(2)
                .take(n)
                .map(|c| CameraImage::rgb565_to_rgb888(c[0], c[1])),
        );
    }
    rgb.resize(n, [0, 0, 0]);
    CameraImage { width, height, rgb }
}

/// Crop the centre of `img` (which spans `img_fov` radians horizontally) to `want_fov`
/// radians and sample it down to `out_w × out_h` cells by taking the pixel nearest each
/// cell centre. Cells are square in sensor pixels, as the firmware's zoom makes them; the
/// crop height is clamped to the image. Used for the WiFi 160 × 120 frame and the e-puck2
/// serial camera (whose zoom is limited to 1, 2 or 4).
pub fn crop_subsample(
    img: &CameraImage,
    img_fov: f32,
    want_fov: f32,
    out_w: u16,
    out_h: u16,
) -> CameraImage {
    let (w, h) = (f32::from(img.width), f32::from(img.height));
    if img.width == 0 || img.height == 0 || out_w == 0 || out_h == 0 {
        return CameraImage {
            width: out_w,
            height: out_h,
            rgb: vec![[0, 0, 0]; usize::from(out_w) * usize::from(out_h)],
        };
    }
    let ratio = if img_fov > 0.0 {
        (want_fov / img_fov).clamp(0.0, 1.0)
    } else {
        1.0
    };
    let crop_w = (w * ratio).max(1.0);
    let cell = crop_w / f32::from(out_w);
    let crop_h = (cell * f32::from(out_h)).min(h);
    let x0 = (w - crop_w) / 2.0;
    let y0 = (h - crop_h) / 2.0;
    let mut rgb = Vec::with_capacity(usize::from(out_w) * usize::from(out_h));
    for j in 0..out_h {
        let y = (y0 + (f32::from(j) + 0.5) * crop_h / f32::from(out_h)) as u16;
        for i in 0..out_w {
            let x = (x0 + (f32::from(i) + 0.5) * crop_w / f32::from(out_w)) as u16;
            let x = x.min(img.width - 1);
            let y = y.min(img.height - 1);
            rgb.push(img.pixel(x, y).unwrap_or([0, 0, 0]));
        }
    }
    CameraImage {
        width: out_w,
        height: out_h,
        rgb,
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn paper_geometry_spans_0_3_rad() {
        let g = CameraGeometry {
            mode: MODE_RGB565,
            width: 15,
            height: 3,
            zoom: 15,
        };
        assert_eq!(g.pixel_bytes(), 90);
        assert!((g.fov_rad() - 0.3).abs() < 1e-6);
    }

    #[test]
    fn crop_identity_when_sizes_match() {
        let img = CameraImage {
            width: 3,
            height: 2,
            rgb: (0..6u8).map(|i| [i, i, i]).collect(),
        };
        assert_eq!(crop_subsample(&img, 0.3, 0.3, 3, 2), img);
    }

    #[test]
    fn crop_takes_the_centre() {
        // 160x120, column index as red: a 0.3 rad crop out of 0.853 rad is 56.25 columns.
        let img = CameraImage {
            width: 160,
            height: 120,
            rgb: (0..160 * 120).map(|i| [(i % 160) as u8, 0, 0]).collect(),
        };
        let out = crop_subsample(&img, 0.84, 0.3, 15, 3);
        assert_eq!(out.rgb.len(), 45);
        let first = out.rgb[0][0];
        let last = out.rgb[14][0];
        assert!((51..=54).contains(&first), "{first}");
        assert!((105..=108).contains(&last), "{last}");
    }

    #[test]
    fn grey_decodes() {
        let img = decode_pixels(MODE_GREY, 2, 1, &[7, 200]);
        assert_eq!(img.rgb, vec![[7, 7, 7], [200, 200, 200]]);
        assert_eq!(grey_of_rgb565(0xFFFF), 250);
    }
}
