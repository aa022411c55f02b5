//! The one flow colouring of quintet's pictures (preview.png, the flow set's pictures, the
//! gallery): the Middlebury colour coding of Baker et al., "A Database and Evaluation
//! Methodology for Optical Flow" (IJCV 2011), as their `colorcode.cpp` describes it and
//! `flow_vis` / RAFT's `flow_viz` reproduce it.
//!
//! The hue comes from the direction on a wheel of 55 colours in six ramps — red→yellow (15),
//! yellow→green (6), green→cyan (4), cyan→blue (11), blue→magenta (13), magenta→red (6), each
//! ramp stepping one channel by ⌊255·i/n⌋ — with linear interpolation between neighbouring
//! colours; the saturation comes from the length: white at 0, the wheel's colour at `largest`,
//! and beyond it the colour darkened to 75%. Flow is in image axes (x right, y down), so in a
//! picture a flow to the right is red, down is orange-yellow, left is cyan-blue and up is
//! violet-blue; [`legend`] draws the wheel the way it reads.

/// The lengths of the wheel's six ramps, in order (see [`ramp_colour`]).
const RAMPS: [usize; 6] = [15, 6, 4, 11, 13, 6];

/// Colours on the wheel: 15 + 6 + 4 + 11 + 13 + 6.
pub const WHEEL_COLOURS: usize = 55;

/// The 55 colours of the wheel, in order of angle: `WHEEL[0]` is red (flow to the right).
pub const WHEEL: [[u8; 3]; WHEEL_COLOURS] = wheel();

/// Colour `i` of ramp `r` (of length `n`): one channel moves by ⌊255·i/n⌋ between the ramp's
/// two end colours.
const fn ramp_colour(r: usize, i: usize, n: usize) -> [u8; 3] {
    let t = (255 * i / n) as u8;
    match r {
        0 => [255, t, 0],       // red → yellow
        1 => [255 - t, 255, 0], // yellow → green
        2 => [0, 255, t],       // green → cyan
        3 => [0, 255 - t, 255], // cyan → blue
        4 => [t, 0, 255],       // blue → magenta
        _ => [255, 0, 255 - t], // magenta → red
    }
}

const fn wheel() -> [[u8; 3]; WHEEL_COLOURS] {
    let mut colours = [[0u8; 3]; WHEEL_COLOURS];
    let (mut r, mut k) = (0, 0);
    while r < RAMPS.len() {
        let mut i = 0;
        while i < RAMPS[r] {
            colours[k] = ramp_colour(r, i, RAMPS[r]);
            i += 1;
            k += 1;
        }
        r += 1;
    }
    colours
}

/// The Middlebury colour of a flow vector (pixels, x right, y down), saturated at length
/// `largest`: white for no motion, the wheel's colour of its direction at `largest`, that colour
/// at 75% beyond. A non-finite flow is black (Middlebury's "unknown flow"); a `largest` that is
/// not positive and finite counts every non-zero flow as beyond it.
pub fn middlebury(flow: [f32; 2], largest: f32) -> [u8; 3] {
    let [u, v] = flow.map(f64::from);
    if !(u.is_finite() && v.is_finite()) {
        return [0, 0, 0];
    }
    let length = u.hypot(v);
    let largest = f64::from(largest);
    let rad = if length == 0.0 {
        0.0
    } else if largest > 0.0 && largest.is_finite() {
        length / largest
    } else {
        f64::INFINITY
    };
    // The angle of the flow reversed, in (−1, 1]·π, onto the wheel's 0 … 54.
    let a = (-v).atan2(-u) / std::f64::consts::PI;
    let fk = ((a + 1.0) / 2.0 * (WHEEL_COLOURS - 1) as f64).clamp(0.0, (WHEEL_COLOURS - 1) as f64);
    let k0 = fk as usize;
    let k1 = (k0 + 1) % WHEEL_COLOURS;
    let f = fk - k0 as f64;
    std::array::from_fn(|c| {
        let col = ((1.0 - f) * f64::from(WHEEL[k0][c]) + f * f64::from(WHEEL[k1][c])) / 255.0;
        let col = if rad <= 1.0 { 1.0 - rad * (1.0 - col) } else { col * 0.75 };
        (255.0 * col.clamp(0.0, 1.0)) as u8
    })
}

/// A square legend of the wheel, `size` × `size` pixels, RGB, row-major, row 0 at the top:
/// each pixel inside the disc of diameter `size` has the colour of the flow from the picture's
/// centre to the pixel's centre, saturated at the disc's edge (so the edge is the wheel's own
/// colours); outside the disc it is white.
pub fn legend(size: u32) -> Vec<u8> {
    let radius = f64::from(size) / 2.0;
    let mut rgb = Vec::with_capacity(size as usize * size as usize * 3);
    for y in 0..size {
        for x in 0..size {
            let (dx, dy) = (f64::from(x) + 0.5 - radius, f64::from(y) + 0.5 - radius);
            let colour = if dx.hypot(dy) <= radius {
                middlebury([dx as f32, dy as f32], radius as f32)
            } else {
                [255, 255, 255]
            };
            rgb.extend_from_slice(&colour);
        }
    }
    rgb
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn the_wheel_has_its_ramps_ends() {
        assert_eq!(WHEEL[0], [255, 0, 0]);
        assert_eq!(WHEEL[15], [255, 255, 0]);
        assert_eq!(WHEEL[21], [0, 255, 0]);
        assert_eq!(WHEEL[25], [0, 255, 255]);
        assert_eq!(WHEEL[36], [0, 0, 255]);
        assert_eq!(WHEEL[49], [255, 0, 255]);
        // ⌊255·i/n⌋ steps: the second colour of the red → yellow ramp, the last of magenta → red.
        assert_eq!(WHEEL[1], [255, 17, 0]);
        assert_eq!(WHEEL[54], [255, 0, 43]);
    }

    #[test]
    fn colours_at_the_axes() {
        // Right: wheel colour 0. Left: fk = 27, colour 2 of cyan → blue. Down: fk = 13.5,
        // between colours 13 and 14 of red → yellow. Up: fk = 40.5, between colours 4 and 5 of
        // blue → magenta.
        assert_eq!(middlebury([1.0, 0.0], 1.0), [255, 0, 0]);
        assert_eq!(middlebury([-1.0, 0.0], 1.0), [0, 209, 255]);
        assert_eq!(middlebury([0.0, 1.0], 1.0), [255, ((221.0 + 238.0) / 2.0) as u8, 0]);
        assert_eq!(middlebury([0.0, -1.0], 1.0), [((78.0 + 98.0) / 2.0) as u8, 0, 255]);
        // Scale does not change the hue.
        assert_eq!(middlebury([7.0, 0.0], 7.0), [255, 0, 0]);
    }

    #[test]
    fn no_motion_is_white_and_largest_is_saturated() {
        assert_eq!(middlebury([0.0, 0.0], 5.0), [255, 255, 255]);
        assert_eq!(middlebury([0.0, 0.0], 0.0), [255, 255, 255]);
        // Half way: half way to white, ⌊⌋ as in colorcode.cpp.
        assert_eq!(middlebury([0.5, 0.0], 1.0), [255, 127, 127]);
        assert_eq!(middlebury([3.0, 4.0], 5.0), middlebury([6.0, 8.0], 10.0));
        // Beyond `largest`: darkened to 75%.
        assert_eq!(middlebury([2.0, 0.0], 1.0), [191, 0, 0]);
        assert_eq!(middlebury([1.0, 0.0], 0.0), [191, 0, 0]);
        assert_eq!(middlebury([f32::NAN, 0.0], 1.0), [0, 0, 0]);
        assert_eq!(middlebury([1.0, 0.0], f32::NAN), [191, 0, 0]);
    }

    #[test]
    fn interpolates_between_neighbours_with_the_published_seam() {
        // Colour 0 and colour 54 both sit at the −x direction of the reversed flow (fk = 0 at
        // angle −π, 54 at +π), as in colorcode.cpp: a flow a hair below the +x axis (down) is
        // colour 0, a hair above it (up) colour 54.
        assert_eq!(middlebury([0.999, 1e-4], 1.0)[1..], [0, 0]);
        let above = middlebury([0.999, -1e-6], 1.0);
        assert!(above[0] == 255 && above[1] <= 1 && above[2].abs_diff(WHEEL[54][2]) <= 1, "{above:?}");
        let every: Vec<[u8; 3]> = (0..360)
            .map(|d| f64::from(d).to_radians())
            .map(|a| middlebury([a.cos() as f32, a.sin() as f32], 1.01))
            .collect();
        // Nearly saturated all round: neighbouring colours share a full channel and an empty one.
        assert!(every.iter().all(|c| *c.iter().max().unwrap() >= 252 && *c.iter().min().unwrap() <= 3), "{every:?}");
    }

    #[test]
    fn the_legend_is_white_in_the_middle_and_saturated_at_its_edge() {
        let size = 64;
        let rgb = legend(size);
        assert_eq!(rgb.len(), 64 * 64 * 3);
        let at = |x: usize, y: usize| -> [u8; 3] { rgb[(y * 64 + x) * 3..][..3].try_into().unwrap() };
        assert!(at(31, 31).iter().all(|&c| c >= 245), "{:?}", at(31, 31));
        assert_eq!(at(0, 0), [255, 255, 255]);
        // The right edge of the disc, just below the middle: nearly saturated red.
        let right = at(63, 32);
        assert!(right[0] == 255 && right[1] < 12 && right[2] < 12, "{right:?}");
        assert_eq!(legend(size), rgb);
    }
}
