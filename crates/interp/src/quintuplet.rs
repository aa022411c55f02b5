//! Quintuplets: five rendered frames, each with colour and auxiliary buffers, as laid down by
//! the frame data contract (`frame_0.exr` … `frame_4.exr` in a sample directory).

use std::path::Path;

use anyhow::{ensure, Context, Result};

use quintet_contract::channels::quintuplet::{
    flow_to, reliable_to, ALBEDO, COLOR, DEPTH, FLOW, ID, NORMAL, RELIABLE, SURFACE_CLASS, VISIBLE,
};
use quintet_contract::{frame_file, ENVIRONMENT_DEPTH, HALF_MAX};

use crate::exr_io::{ChannelImage, ExrChannels, ExrWriter, HalfImage};
use crate::image::Image;

pub use quintet_contract::FRAME_COUNT;

/// Motion of the surface seen at each pixel of one frame to another frame J.
#[derive(Debug, Clone, PartialEq)]
pub struct Motion {
    /// 2 channels: pixels to move right and down to reach the point in frame J.
    pub flow: Image,
    /// 1 channel: 1 where the point is inside frame J and not occluded there, else 0.
    pub visible: Image,
    /// 1 channel: 1 where the motion carries the colour too (`flow_to_J.reliable`), else 0;
    /// `None` for datasets written before the channel.
    pub reliable: Option<Image>,
}

/// One rendered frame.
#[derive(Debug, Clone, PartialEq)]
pub struct Frame {
    /// Linear-light RGB.
    pub color: Image,
    /// RGB albedo of the first hit, 0 where no surface.
    pub albedo: Image,
    /// World-space unit shading normal (3 channels), 0 where no surface.
    pub normal: Image,
    /// Camera-space depth along the forward axis (1 channel), `+inf` for the environment.
    pub depth: Image,
    /// Primitive index per pixel, [`quintet_contract::NO_ID`] for none.
    pub id: Vec<u32>,
    /// [`quintet_contract::SurfaceClass`] code per pixel; `None` for datasets written before
    /// the channel.
    pub surface_class: Option<Vec<u32>>,
    /// `motion[j]`: motion to frame j, `None` for the frame itself or when not rendered.
    pub motion: Vec<Option<Motion>>,
}

impl Frame {
    /// Width in pixels.
    pub fn width(&self) -> usize {
        self.color.width()
    }

    /// Height in pixels.
    pub fn height(&self) -> usize {
        self.color.height()
    }

    /// Reads frame `index` from a contract EXR file; `flow_to_J` channels are optional per J.
    pub fn load(path: &Path, index: usize) -> Result<Self> {
        let file = ExrChannels::read(path)?;
        let motion = (0..FRAME_COUNT)
            .map(|j| {
                let [x, y, v] = flow_to(j);
                if j == index || !(file.has(&x) || file.has(&y) || file.has(&v)) {
                    return Ok(None);
                }
                let r = reliable_to(j);
                let reliable = file.has(&r).then(|| file.image(&[&r])).transpose()?;
                Ok(Some(Motion { flow: file.image(&[&x, &y])?, visible: file.image(&[&v])?, reliable }))
            })
            .collect::<Result<Vec<_>>>()?;
        Ok(Self {
            color: file.image(COLOR.names)?,
            albedo: file.image(ALBEDO.names)?,
            normal: file.image(NORMAL.names)?,
            depth: file.image(DEPTH.names)?,
            id: file.uint(ID.names[0])?.to_vec(),
            surface_class: file
                .has(SURFACE_CLASS.names[0])
                .then(|| file.uint(SURFACE_CLASS.names[0]).map(<[u32]>::to_vec))
                .transpose()?,
            motion,
        })
    }

    /// Writes the frame as a contract EXR (half colour and buffers, float depth and flow).
    pub fn save(&self, path: &Path) -> Result<()> {
        let mut writer = ExrWriter::new(self.width(), self.height())
            .half_image(COLOR.names, &self.color)
            .half_image(ALBEDO.names, &self.albedo)
            .half_image(NORMAL.names, &self.normal)
            .float(DEPTH.names[0], self.depth.data())
            .uint(ID.names[0], &self.id);
        if let Some(classes) = &self.surface_class {
            writer = writer.uint(SURFACE_CLASS.names[0], classes);
        }
        for (j, motion) in self.motion.iter().enumerate() {
            if let Some(motion) = motion {
                let [x, y, v] = flow_to(j);
                writer = writer
                    .float(&x, &motion.flow.plane(0))
                    .float(&y, &motion.flow.plane(1))
                    .half(&v, motion.visible.data());
                if let Some(reliable) = &motion.reliable {
                    writer = writer.half(&reliable_to(j), reliable.data());
                }
            }
        }
        writer.write(path)
    }

    /// Fails unless every buffer has this frame's size and its contract channel count.
    fn validate(&self, index: usize) -> Result<()> {
        let (w, h) = (self.width(), self.height());
        let expect = |name: &str, image: &Image, channels: usize| {
            ensure!(
                (image.width(), image.height(), image.channels()) == (w, h, channels),
                "frame {index}: {name} is {}x{} with {} channels, expected {w}x{h} with {channels}",
                image.width(),
                image.height(),
                image.channels()
            );
            Ok(())
        };
        expect(COLOR.key, &self.color, COLOR.names.len())?;
        expect(ALBEDO.key, &self.albedo, ALBEDO.names.len())?;
        expect(NORMAL.key, &self.normal, NORMAL.names.len())?;
        expect(DEPTH.key, &self.depth, DEPTH.names.len())?;
        ensure!(self.id.len() == w * h, "frame {index}: id has {} values, expected {}", self.id.len(), w * h);
        if let Some(classes) = &self.surface_class {
            ensure!(
                classes.len() == w * h,
                "frame {index}: {} has {} values, expected {}",
                SURFACE_CLASS.key,
                classes.len(),
                w * h
            );
        }
        ensure!(
            self.motion.len() == FRAME_COUNT,
            "frame {index}: motion has {} entries, expected {FRAME_COUNT}",
            self.motion.len()
        );
        for (j, motion) in self.motion.iter().enumerate() {
            if let Some(motion) = motion {
                let [.., v] = flow_to(j);
                expect(&format!("{} to frame {j}", FLOW.key), &motion.flow, FLOW.names.len())?;
                expect(&v, &motion.visible, VISIBLE.names.len())?;
                if let Some(reliable) = &motion.reliable {
                    expect(&reliable_to(j), reliable, RELIABLE.names.len())?;
                }
            }
        }
        Ok(())
    }

    /// Replaces values the methods cannot use: NaN colour/albedo/normal → 0, infinite colour →
    /// ±half max, NaN depth → `+inf`, non-finite flow → 0 and not visible.
    fn sanitize(&mut self) {
        let finite = |v: &mut f32| *v = if v.is_nan() { 0.0 } else { v.clamp(-HALF_MAX, HALF_MAX) };
        self.color.data_mut().iter_mut().for_each(finite);
        self.albedo.data_mut().iter_mut().for_each(finite);
        self.normal.data_mut().iter_mut().for_each(finite);
        for z in self.depth.data_mut() {
            if z.is_nan() {
                *z = ENVIRONMENT_DEPTH;
            }
        }
        for motion in self.motion.iter_mut().flatten() {
            let visible = motion.visible.data_mut();
            for (vector, v) in motion.flow.data_mut().chunks_exact_mut(2).zip(visible) {
                if !(vector[0].is_finite() && vector[1].is_finite()) {
                    vector.fill(0.0);
                    *v = 0.0;
                }
                *v = if *v > 0.5 { 1.0 } else { 0.0 };
            }
            for r in motion.reliable.iter_mut().flat_map(Image::data_mut) {
                *r = if *r > 0.5 { 1.0 } else { 0.0 };
            }
        }
    }
}

/// Five frames of one size, sanitised for the interpolation methods.
#[derive(Debug, Clone)]
pub struct Quintuplet {
    frames: Vec<Frame>,
}

impl Quintuplet {
    /// Checks that there are five frames of one size with contract-shaped buffers, and
    /// sanitises non-finite values (see the frame's `sanitize`).
    pub fn new(mut frames: Vec<Frame>) -> Result<Self> {
        ensure!(frames.len() == FRAME_COUNT, "a quintuplet has {FRAME_COUNT} frames, got {}", frames.len());
        let size = (frames[0].width(), frames[0].height());
        for (index, frame) in frames.iter_mut().enumerate() {
            ensure!(
                (frame.width(), frame.height()) == size,
                "frame {index} is {}x{}, frame 0 is {}x{}; all frames need one resolution",
                frame.width(),
                frame.height(),
                size.0,
                size.1
            );
            frame.validate(index)?;
            frame.sanitize();
        }
        Ok(Self { frames })
    }

    /// Reads `frame_0.exr` … `frame_4.exr` from a sample directory.
    pub fn load(dir: &Path) -> Result<Self> {
        let frames = (0..FRAME_COUNT)
            .map(|i| {
                let path = dir.join(frame_file(i));
                Frame::load(&path, i).with_context(|| format!("cannot load frame {i} of {}", dir.display()))
            })
            .collect::<Result<Vec<_>>>()?;
        Self::new(frames).with_context(|| format!("invalid quintuplet {}", dir.display()))
    }

    /// Writes the frames as `frame_0.exr` … `frame_4.exr` into an existing directory.
    pub fn save(&self, dir: &Path) -> Result<()> {
        for (i, frame) in self.frames.iter().enumerate() {
            frame.save(&dir.join(frame_file(i)))?;
        }
        Ok(())
    }

    /// The frames, e.g. to alter some and build a new quintuplet.
    pub fn into_frames(self) -> Vec<Frame> {
        self.frames
    }

    /// Frame `index` (0..5).
    pub fn frame(&self, index: usize) -> &Frame {
        &self.frames[index]
    }

    /// Width in pixels.
    pub fn width(&self) -> usize {
        self.frames[0].width()
    }

    /// Height in pixels.
    pub fn height(&self) -> usize {
        self.frames[0].height()
    }
}
