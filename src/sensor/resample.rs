//! Colour images and masks on the depth image's grid. Many RGB-D sensors
//! record colour at an exact multiple of the depth's resolution (a PhoXi's
//! colour at twice its depth, a camera binning depth 2x2): such an image
//! covers the same field of view, so it is brought to the depth's grid by
//! averaging each block of pixels (or, when the depth is the finer, by
//! repeating each pixel). Any other size is a different field of view or an
//! unregistered image, and is refused with the reason.

use image::RgbImage;

/// How an image of `from` pixels maps to a depth grid of `to`: the same
/// size, `Down(k)` (k x k blocks averaged) or `Up(k)` (each pixel repeated
/// k x k). `None` when the sizes are not an exact multiple of the same aspect.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum GridFit {
    /// The same size.
    Same,
    /// The image is `k` times finer: average `k` x `k` blocks.
    Down(usize),
    /// The image is `k` times coarser: repeat each pixel `k` x `k`.
    Up(usize),
}

impl GridFit {
    /// The fit of an image of `(w, h)` to a grid of `(dw, dh)`.
    pub fn of((w, h): (usize, usize), (dw, dh): (usize, usize)) -> Option<GridFit> {
        if (w, h) == (dw, dh) {
            return Some(GridFit::Same);
        }
        if dw > 0 && dh > 0 && w % dw == 0 && h % dh == 0 && w / dw == h / dh && w > dw {
            return Some(GridFit::Down(w / dw));
        }
        if w > 0 && h > 0 && dw % w == 0 && dh % h == 0 && dw / w == dh / h && dw > w {
            return Some(GridFit::Up(dw / w));
        }
        None
    }

    /// The sentence reporting what was done to the image `what` of `from`
    /// pixels to reach `to`, unless nothing was.
    pub fn describe(self, what: &str, (w, h): (usize, usize), (dw, dh): (usize, usize)) -> Option<String> {
        match self {
            GridFit::Same => None,
            GridFit::Down(k) => Some(format!("{what} {w}x{h} averaged {k}x{k} to the depth's {dw}x{dh}")),
            GridFit::Up(k) => Some(format!("{what} {w}x{h} repeated {k}x{k} to the depth's {dw}x{dh}")),
        }
    }

    /// The reason an image of `from` pixels cannot be brought to `to`.
    pub fn refusal(what: &str, (w, h): (usize, usize), (dw, dh): (usize, usize)) -> String {
        format!(
            "{what} is {w}x{h} but the depth image is {dw}x{dh}: not the same size nor an exact multiple of the same aspect, so it does not cover the depth's pixels (register it to the depth, e.g. the driver's aligned-depth or depth-registered output)"
        )
    }
}

/// `image` on the grid `fit` says, `to` pixels.
pub fn fit_color(image: &RgbImage, fit: GridFit, (dw, dh): (usize, usize)) -> RgbImage {
    match fit {
        GridFit::Same => image.clone(),
        GridFit::Down(k) => RgbImage::from_fn(dw as u32, dh as u32, |x, y| {
            let mut sum = [0u32; 3];
            for yy in 0..k as u32 {
                for xx in 0..k as u32 {
                    let p = image.get_pixel(x * k as u32 + xx, y * k as u32 + yy).0;
                    for c in 0..3 {
                        sum[c] += u32::from(p[c]);
                    }
                }
            }
            let n = (k * k) as u32;
            image::Rgb(sum.map(|s| ((s + n / 2) / n) as u8))
        }),
        GridFit::Up(k) => RgbImage::from_fn(dw as u32, dh as u32, |x, y| *image.get_pixel(x / k as u32, y / k as u32)),
    }
}

/// A row-major mask of `(w, h)` on the grid `fit` says, `to` pixels: a
/// block is target when at least half its pixels are.
pub fn fit_mask(mask: &[bool], (w, _h): (usize, usize), fit: GridFit, (dw, dh): (usize, usize)) -> Vec<bool> {
    match fit {
        GridFit::Same => mask.to_vec(),
        GridFit::Down(k) => (0..dw * dh)
            .map(|i| {
                let (x, y) = (i % dw, i / dw);
                let set = (0..k).flat_map(|yy| (0..k).map(move |xx| (y * k + yy) * w + x * k + xx));
                2 * set.filter(|&j| mask[j]).count() >= k * k
            })
            .collect(),
        GridFit::Up(k) => (0..dw * dh).map(|i| mask[(i / dw / k) * w + (i % dw) / k]).collect(),
    }
}

/// `color` brought to the depth grid `size`, with the sentence reporting a
/// resampling of the image `what` names; the reason when it cannot be.
pub fn color_on_grid(what: &str, color: &RgbImage, size: (usize, usize)) -> Result<(RgbImage, Option<String>), String> {
    let own = (color.width() as usize, color.height() as usize);
    let fit = GridFit::of(own, size).ok_or_else(|| GridFit::refusal("colour image", own, size))?;
    Ok((fit_color(color, fit, size), fit.describe(what, own, size)))
}
