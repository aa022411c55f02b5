//! Pull–push hole filling: unknown pixels take the average of the known pixels of the finest
//! coarser level that has any, so holes get values from their surroundings.

use crate::image::Image;

/// Replaces the values of pixels where `known` is false; leaves all zeros if none is known.
pub fn fill_holes(values: &mut Image, known: &[bool]) {
    if known.iter().all(|&k| k) || values.pixel_count() <= 1 {
        return;
    }
    let (w, h, c) = (values.width(), values.height(), values.channels());
    let (w2, h2) = (w.div_ceil(2), h.div_ceil(2));
    let mut coarse = Image::new(w2, h2, c);
    let mut coarse_known = vec![false; w2 * h2];
    for y2 in 0..h2 {
        for x2 in 0..w2 {
            let mut sum = vec![0.0; c];
            let mut count = 0.0;
            for (x, y) in [(2 * x2, 2 * y2), (2 * x2 + 1, 2 * y2), (2 * x2, 2 * y2 + 1), (2 * x2 + 1, 2 * y2 + 1)] {
                if x < w && y < h && known[y * w + x] {
                    sum.iter_mut().zip(values.pixel(x, y)).for_each(|(s, v)| *s += v);
                    count += 1.0;
                }
            }
            if count > 0.0 {
                let i = (y2 * w2 + x2) * c;
                coarse.data_mut()[i..i + c].iter_mut().zip(&sum).for_each(|(o, s)| *o = s / count);
                coarse_known[y2 * w2 + x2] = true;
            }
        }
    }
    if !coarse_known.iter().any(|&k| k) {
        return;
    }
    fill_holes(&mut coarse, &coarse_known);
    for y in 0..h {
        for x in 0..w {
            if !known[y * w + x] {
                let i = (y * w + x) * c;
                let from = coarse.pixel(x / 2, y / 2).to_vec();
                values.data_mut()[i..i + c].copy_from_slice(&from);
            }
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn fills_from_neighbours_and_survives_nothing_known() {
        let mut image = Image::from_vec(3, 1, 1, vec![2.0, 0.0, 4.0]).unwrap();
        fill_holes(&mut image, &[true, false, true]);
        assert!(image.data()[1] > 1.9 && image.data()[1] < 4.1, "{:?}", image.data());
        let mut none = Image::new(4, 4, 2);
        fill_holes(&mut none, &[false; 16]);
        assert!(none.data().iter().all(|&v| v == 0.0));
    }
}
