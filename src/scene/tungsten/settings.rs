//! Tungsten's render settings beyond what [`RenderSettings`](super::super::model::RenderSettings)
//! takes over (`spp`, `max_bounces`, `reconstruction_filter`, `stratified_sampler`): each is
//! read here and is either what quintet renders anyway (silent) or warned about with what
//! quintet does instead. Defaults are Tungsten's (`RendererSettings.hpp`, `TraceSettings.hpp`,
//! `Camera.cpp`), so a file that omits a key is judged by what Tungsten would do with it.

use super::super::model::Approximation;
use super::super::node::{Error, Node};
use super::Loader;

/// Tungsten's own output and run control: where its files go, resuming, checkpoints, its time
/// limit and progressive steps, its choice of BVH, its debugging checks. None changes the
/// image, and quintet writes the data contract's files instead.
const RUN_CONTROL: [(&str, &str); 12] = [
    ("renderer", "output_directory"),
    ("renderer", "output_file"),
    ("renderer", "hdr_output_file"),
    ("renderer", "variance_output_file"),
    ("renderer", "resume_render_file"),
    ("renderer", "overwrite_output_files"),
    ("renderer", "enable_resume_render"),
    ("renderer", "checkpoint_interval"),
    ("renderer", "timeout"),
    ("renderer", "spp_step"),
    ("renderer", "output_buffers"),
    ("renderer", "scene_bvh"),
];

impl Loader {
    /// Reads the settings quintet does not take over and warns where the image would differ.
    pub(super) fn audit_settings(&mut self, root: &Node<'_>) -> Result<(), Error> {
        let mut run_control = Vec::new();
        for (object, key) in RUN_CONTROL {
            if root.with(object, |o| Ok(o.with(key, |_| Ok(()))?.is_some()))? == Some(true) {
                run_control.push(format!("`{object}.{key}`"));
            }
        }
        if !run_control.is_empty() {
            self.warn_setting(
                &run_control.join(", "),
                "Tungsten's own output and run control: they do not change the image and are not used \
                 (quintet writes the data contract's files)",
            );
        }
        let adaptive = root.with("renderer", |r| r.bool_or("adaptive_sampling", true))?.unwrap_or(true);
        if adaptive {
            self.warn_setting(
                "`renderer.adaptive_sampling` (Tungsten's default: on)",
                "quintet renders the same spp in every pixel where Tungsten moves samples to the noisy \
                 ones: the same expected image, its noise spread differently",
            );
        }
        let tonemap = root.with("camera", |c| c.with("tonemap", |t| t.as_str().map(str::to_owned)))?.flatten();
        if let Some(name) = tonemap {
            self.warn_setting(
                "`camera.tonemap`",
                format!(
                    "`{name}` is not applied: frames are linear radiance (the data contract), previews use \
                     quintet's own sRGB curve"
                ),
            );
        }
        root.with("integrator", |integrator| self.audit_integrator(&integrator))?;
        Ok(())
    }

    fn audit_integrator(&mut self, integrator: &Node<'_>) -> Result<(), Error> {
        let min_bounces = integrator.f64_or("min_bounces", 0.0)?;
        if min_bounces > 0.0 {
            self.warn_setting(
                "`integrator.min_bounces`",
                format!(
                    "{min_bounces} is not rendered: light of paths shorter than that, which Tungsten leaves \
                     out, is counted"
                ),
            );
        }
        for key in ["enable_light_sampling", "enable_volume_light_sampling"] {
            if !integrator.bool_or(key, true)? {
                self.warn_setting(
                    &format!("`integrator.{key}`"),
                    "`false` is not honoured: emitters are sampled (the same expected image, less noise)",
                );
            }
        }
        if !integrator.bool_or("enable_two_sided_shading", true)? {
            self.warn_setting(
                "`integrator.enable_two_sided_shading`",
                "`false` is not honoured: opaque surfaces are shaded on both sides",
            );
        }
        if integrator.bool_or("enable_consistency_checks", false)? {
            self.warn_setting(
                "`integrator.enable_consistency_checks`",
                "Tungsten's debugging checks are not run (they do not change the image)",
            );
        }
        Ok(())
    }

    /// One warning about a setting, named by its JSON path(s).
    fn warn_setting(&mut self, paths: &str, message: impl Into<String>) {
        let approximation = Approximation { object: paths.to_string(), message: message.into() };
        if !self.approximations.contains(&approximation) {
            self.approximations.push(approximation);
        }
    }
}

#[cfg(test)]
mod tests {
    use super::super::load_str;

    /// The warnings of a scene lit by a constant sky, with `settings` as its top-level members.
    fn warnings(settings: &str) -> Vec<String> {
        let scene =
            load_str(&format!(r#"{{"primitives": [{{"type": "infinite_sphere", "emission": 1.0}}], {settings}}}"#))
                .unwrap();
        scene.approximations.iter().map(|a| format!("{}: {}", a.object, a.message)).collect()
    }

    /// Every setting of a Bitterli file is read: what quintet renders alike is silent, the rest
    /// warned, and nothing falls through to the generic "does not read this key".
    #[test]
    fn every_setting_is_honoured_or_warned() {
        let lines = warnings(
            r#""renderer": {"output_file": "a.png", "hdr_output_file": "a.exr", "overwrite_output_files": false,
                             "adaptive_sampling": true, "enable_resume_render": false, "stratified_sampler": true,
                             "scene_bvh": true, "spp": 64, "spp_step": 16, "checkpoint_interval": "0", "timeout": "0",
                             "resume_render_file": "r.dat"},
                "camera": {"tonemap": "filmic", "resolution": [8, 8], "reconstruction_filter": "tent"},
                "integrator": {"type": "path_tracer", "min_bounces": 0, "max_bounces": 64,
                               "enable_consistency_checks": false, "enable_two_sided_shading": true,
                               "enable_light_sampling": true, "enable_volume_light_sampling": true}"#,
        );
        assert!(lines.iter().all(|l| !l.contains("does not read this key")), "{lines:#?}");
        assert_eq!(lines.len(), 3, "{lines:#?}");
        assert!(lines.iter().any(|l| l.contains("`renderer.output_file`") && l.contains("`renderer.timeout`")));
        assert!(lines.iter().any(|l| l.contains("adaptive_sampling")));
        assert!(lines.iter().any(|l| l.contains("`camera.tonemap`: `filmic` is not applied")));
    }

    #[test]
    fn settings_that_change_the_image_are_warned() {
        let lines = warnings(
            r#""renderer": {"adaptive_sampling": false},
                "integrator": {"min_bounces": 2, "enable_light_sampling": false, "enable_two_sided_shading": false}"#,
        );
        assert_eq!(lines.len(), 3, "{lines:#?}");
        assert!(lines.iter().any(|l| l.contains("`integrator.min_bounces`: 2 is not rendered")));
        assert!(lines.iter().any(|l| l.contains("`integrator.enable_light_sampling`: `false` is not honoured")));
        assert!(lines.iter().any(|l| l.contains("`integrator.enable_two_sided_shading`: `false`")));
    }
}
