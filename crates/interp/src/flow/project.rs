//! Projecting key-to-key flow to an intermediate time by forward splatting.
//!
//! Every pixel of key a moves along its flow to b and lands at `p + t F(p)`; every pixel of b
//! lands at `p + (1 - t) G(p)`. Where several land on one pixel, the one whose flow best
//! explains the colours (lowest photometric error, occluded pixels penalised) wins; a lock-free
//! minimum over (priority, source index) keeps this deterministic under threads. Pixels nobody
//! lands on are disocclusions and get their flow by [`fill_holes`].

use std::sync::atomic::{AtomicU64, Ordering};

use rayon::prelude::*;

use super::fill::fill_holes;
use crate::image::Image;

/// Added to the priority of a source pixel that the other key does not see.
const OCCLUDED_PENALTY: f32 = 1.0;

/// Flow from the intermediate time to both keys, with what each key sees.
#[derive(Debug, Clone)]
pub struct MidFlow {
    /// 2 channels: displacement from time t to key a.
    pub to_a: Image,
    /// 2 channels: displacement from time t to key b.
    pub to_b: Image,
    /// 2 channels: 1 where key a (channel 0) / key b (channel 1) is believed to see the pixel.
    pub visible: Image,
}

/// Inputs of [`project_to_time`] that belong to one key.
pub struct KeySide<'a> {
    /// The key's image (any channels), to judge matches.
    pub image: &'a Image,
    /// Flow from this key to the other one.
    pub flow: &'a Image,
    /// 1 where the other key sees this key's pixel (forward–backward consistent).
    pub visible: &'a Image,
}

/// Splats both keys' flows to time `t` ∈ (0, 1) between key a (t = 0) and key b (t = 1).
pub fn project_to_time(a: &KeySide, b: &KeySide, t: f32) -> MidFlow {
    let (w, h) = (a.image.width(), a.image.height());
    let n = w * h;
    let winners: Vec<AtomicU64> = (0..n).map(|_| AtomicU64::new(u64::MAX)).collect();
    let sides = [(a, b, t), (b, a, 1.0 - t)];
    (0..2 * n).into_par_iter().for_each(|source| {
        let (this, other, step) = sides[source / n];
        let p = source % n;
        let (x, y) = ((p % w) as f32, (p / w) as f32);
        let f = this.flow.pixel(p % w, p / w);
        let (tx, ty) = ((x + step * f[0]).round(), (y + step * f[1]).round());
        if !(tx >= 0.0 && ty >= 0.0 && tx < w as f32 && ty < h as f32) {
            return;
        }
        let priority = photometric_error(this.image, other.image, p % w, p / w, f)
            + if this.visible.data()[p] > 0.5 { 0.0 } else { OCCLUDED_PENALTY };
        let key = (u64::from(priority.to_bits()) << 32) | source as u64;
        winners[ty as usize * w + tx as usize].fetch_min(key, Ordering::Relaxed);
    });

    let mut mid = MidFlow { to_a: Image::new(w, h, 2), to_b: Image::new(w, h, 2), visible: Image::new(w, h, 2) };
    let mut known = vec![false; n];
    for (target, winner) in winners.iter().enumerate() {
        let key = winner.load(Ordering::Relaxed);
        let (to_a, to_b, seen) = if key == u64::MAX {
            ([0.0; 2], [0.0; 2], [1.0, 1.0])
        } else {
            known[target] = true;
            let source = (key & u64::from(u32::MAX)) as usize;
            let p = source % n;
            let f = sides[source / n].0.flow.pixel(p % w, p / w);
            let other_sees = sides[source / n].0.visible.data()[p];
            if source < n {
                ([-t * f[0], -t * f[1]], [(1.0 - t) * f[0], (1.0 - t) * f[1]], [1.0, other_sees])
            } else {
                ([t * f[0], t * f[1]], [-(1.0 - t) * f[0], -(1.0 - t) * f[1]], [other_sees, 1.0])
            }
        };
        let i = 2 * target;
        mid.to_a.data_mut()[i..i + 2].copy_from_slice(&to_a);
        mid.to_b.data_mut()[i..i + 2].copy_from_slice(&to_b);
        mid.visible.data_mut()[i..i + 2].copy_from_slice(&seen);
    }
    fill_holes(&mut mid.to_a, &known);
    fill_holes(&mut mid.to_b, &known);
    mid
}

/// Mean absolute difference between `this` at (x, y) and `other` at (x, y) + `f`.
fn photometric_error(this: &Image, other: &Image, x: usize, y: usize, f: &[f32]) -> f32 {
    let mut sample = vec![0.0; other.channels()];
    other.sample_bilinear(x as f32 + f[0], y as f32 + f[1], &mut sample);
    let sum: f32 = this.pixel(x, y).iter().zip(&sample).map(|(a, b)| (a - b).abs()).sum();
    let error = sum / this.channels().max(1) as f32;
    if error.is_finite() {
        error
    } else {
        OCCLUDED_PENALTY
    }
}
