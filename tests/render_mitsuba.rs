//! Rendering through the real Mitsuba 3 at tiny resolutions: plausible colour on the real
//! scenes, exact auxiliary buffers on an analytic scene, determinism, and the extremes (the
//! contract's checks live in `common::contract`, shared with the Blender backend's tests).

mod common;

use common::contract;
use quintet::frame::FrameBuffers;
use quintet::render::Request;
use quintet::scene::Scene;

fn render(scene: &Scene, request: Request) -> FrameBuffers {
    common::mitsuba().render(scene, request).unwrap().buffers
}

#[test]
fn real_scenes_render_plausibly() {
    contract::real_scenes_render_plausibly(&mut render);
}

#[test]
fn auxiliary_buffers_match_the_analytic_answer() {
    contract::auxiliary_buffers_match_the_analytic_answer(&mut render);
}

#[test]
fn the_same_scene_twice_gives_identical_auxiliary_buffers() {
    contract::the_same_scene_twice_gives_identical_auxiliary_buffers(&mut render);
}

#[test]
fn extreme_fields_of_view() {
    contract::extreme_fields_of_view(&mut render);
}

#[test]
fn tiny_and_odd_resolutions() {
    contract::tiny_and_odd_resolutions(&mut render);
}

#[test]
fn tiny_and_huge_scenes() {
    contract::tiny_and_huge_scenes(&mut render);
}

#[test]
fn up_parallel_to_the_view_renders() {
    contract::up_parallel_to_the_view_renders(&mut render);
}

#[test]
fn zero_and_huge_emission() {
    contract::zero_and_huge_emission(&mut render);
}

#[test]
fn textures_are_the_right_way_up() {
    contract::textures_are_the_right_way_up(&mut render);
}
