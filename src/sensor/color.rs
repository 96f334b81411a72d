//! Colour images and the target detector of the paper's robot (§V-E: "an
//! HSV color detector to get the binary target segmentation mask").
//!
//! Hue, saturation and value are in OpenCV's 8-bit ranges (`cv::COLOR_RGB2HSV`):
//! H in [0, 180) (degrees halved), S and V in [0, 255]. A detector range whose
//! `h_min` exceeds `h_max` wraps through 0, as red's does.

use std::fmt;
use std::str::FromStr;

use image::RgbImage;
use serde::{Deserialize, Serialize};

use crate::geometry::{BinaryGrid, ContourTracer, Kernel};
use crate::{Error, Result};

/// One 8-bit RGB pixel as OpenCV's 8-bit HSV `(h, s, v)`: `v = max`,
/// `s = 255 (max - min) / max`, `h` the hue in degrees halved, rounded.
pub fn rgb_to_hsv([r, g, b]: [u8; 3]) -> (u8, u8, u8) {
    let (rf, gf, bf) = (f64::from(r), f64::from(g), f64::from(b));
    let max = rf.max(gf).max(bf);
    let min = rf.min(gf).min(bf);
    let delta = max - min;
    let s = if max > 0.0 { (255.0 * delta / max).round() } else { 0.0 };
    let h_deg = if delta == 0.0 {
        0.0
    } else if max == rf {
        60.0 * (gf - bf) / delta
    } else if max == gf {
        120.0 + 60.0 * (bf - rf) / delta
    } else {
        240.0 + 60.0 * (rf - gf) / delta
    };
    let h_deg = if h_deg < 0.0 { h_deg + 360.0 } else { h_deg };
    // 360 deg rounds to H = 180, which is H = 0.
    let h = (h_deg / 2.0).round() % 180.0;
    (h as u8, s as u8, max as u8)
}

/// HSV (hue in degrees [0, 360), saturation and value in [0, 1]) to 8-bit RGB.
pub fn hsv_to_rgb(h_deg: f64, s: f64, v: f64) -> [u8; 3] {
    let c = v * s;
    let hp = h_deg.rem_euclid(360.0) / 60.0;
    let x = c * (1.0 - (hp % 2.0 - 1.0).abs());
    let (r, g, b) = match hp as u32 {
        0 => (c, x, 0.0),
        1 => (x, c, 0.0),
        2 => (0.0, c, x),
        3 => (0.0, x, c),
        4 => (x, 0.0, c),
        _ => (c, 0.0, x),
    };
    let m = v - c;
    [r, g, b].map(|u| ((u + m) * 255.0).round().clamp(0.0, 255.0) as u8)
}

/// The pixels an HSV detector accepts: hue in `[h_min, h_max]` (wrapping
/// through 0 when `h_min > h_max`), saturation at least `s_min`, value at
/// least `v_min`. OpenCV's ranges: H in [0, 180), S and V in [0, 255].
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize)]
pub struct HsvRange {
    /// Lowest hue.
    pub h_min: u8,
    /// Highest hue (below `h_min`: the range wraps through 0).
    pub h_max: u8,
    /// Lowest saturation.
    pub s_min: u8,
    /// Lowest value.
    pub v_min: u8,
}

impl Default for HsvRange {
    /// Red like the paper's bulb: hue within 10 (20 deg) of pure red on
    /// either side, saturated (S >= 100), and not in deep shadow (V >= 50).
    fn default() -> Self {
        HsvRange { h_min: 170, h_max: 10, s_min: 100, v_min: 50 }
    }
}

impl HsvRange {
    /// Checks that both hues lie in [0, 180).
    pub fn validate(&self) -> Result<()> {
        for (what, h) in [("H_MIN", self.h_min), ("H_MAX", self.h_max)] {
            if h >= 180 {
                return Err(Error::invalid("HSV range", format!("{what} {h} is outside OpenCV's hue range [0, 180)")));
            }
        }
        Ok(())
    }

    /// Whether `(h, s, v)` lies in the range.
    pub fn contains(&self, (h, s, v): (u8, u8, u8)) -> bool {
        let hue = if self.h_min <= self.h_max {
            (self.h_min..=self.h_max).contains(&h)
        } else {
            h >= self.h_min || h <= self.h_max
        };
        hue && s >= self.s_min && v >= self.v_min
    }
}

impl fmt::Display for HsvRange {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        write!(f, "{},{},{},{}", self.h_min, self.h_max, self.s_min, self.v_min)
    }
}

impl FromStr for HsvRange {
    type Err = Error;

    /// `H_MIN,H_MAX,S_MIN,V_MIN`, e.g. `170,10,100,50`.
    fn from_str(text: &str) -> Result<Self> {
        let bad = |problem: String| {
            Error::invalid(
                "HSV range",
                format!("{text:?}: {problem} (expected H_MIN,H_MAX,S_MIN,V_MIN, e.g. 170,10,100,50)"),
            )
        };
        let parts: Vec<&str> = text.split(',').map(str::trim).collect();
        let [h_min, h_max, s_min, v_min] = parts[..] else {
            return Err(bad(format!("{} values where four are needed", parts.len())));
        };
        let value = |name: &str, v: &str| {
            v.parse::<u8>().map_err(|_| bad(format!("{name} {v:?} is not an integer in [0, 255]")))
        };
        let range = HsvRange {
            h_min: value("H_MIN", h_min)?,
            h_max: value("H_MAX", h_max)?,
            s_min: value("S_MIN", s_min)?,
            v_min: value("V_MIN", v_min)?,
        };
        range.validate().map_err(|e| bad(e.to_string()))?;
        Ok(range)
    }
}

/// The paper's target detector: an HSV threshold followed by a small
/// morphological opening (erosion then dilation, OpenCV's `MORPH_OPEN`) that
/// removes specks of target colour.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize)]
pub struct HsvDetector {
    /// The accepted colours.
    pub range: HsvRange,
    /// Side of the opening's elliptical kernel, pixels (0 or 1: no opening).
    pub opening: usize,
}

impl Default for HsvDetector {
    fn default() -> Self {
        HsvDetector { range: HsvRange::default(), opening: 3 }
    }
}

impl HsvDetector {
    /// The detector with `range` and the default opening.
    pub fn with_range(range: HsvRange) -> Self {
        HsvDetector { range, ..HsvDetector::default() }
    }

    /// The pixels of `image` in range, without the opening.
    pub fn threshold(&self, image: &RgbImage) -> BinaryGrid {
        let (w, h) = (image.width() as usize, image.height() as usize);
        let cells = image.pixels().map(|p| u8::from(self.range.contains(rgb_to_hsv(p.0)))).collect();
        BinaryGrid { width: w, height: h, cells }
    }

    /// The target mask of `image`, row-major, opened with `morphology`.
    pub fn detect(&self, image: &RgbImage, morphology: &dyn ContourTracer) -> Result<Vec<bool>> {
        self.range.validate()?;
        let mut grid = self.threshold(image);
        if self.opening > 1 {
            let kernel = Kernel::Ellipse(self.opening);
            grid = morphology.erode(&grid, kernel, 1)?;
            grid = morphology.dilate(&grid, kernel, 1)?;
        }
        Ok(grid.cells.into_iter().map(|c| c != 0).collect())
    }
}
