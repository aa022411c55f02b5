//! Drawing variants, before anything renders: the generator does not reject a variant for its
//! own dice. Over the embedded quick recipe's scenes and many seeds, no variant is rejected
//! for an added object's motion, the redraws are recorded, and a draw is a pure function of
//! its seed.

use std::collections::BTreeMap;

use quintet::recipe::LoadedRecipe;
use quintet::variant::{self, BaseScene};

/// Variants drawn per scene.
const DRAWS: u32 = 40;

fn quick_scenes() -> (LoadedRecipe, Vec<BaseScene>) {
    let recipe = LoadedRecipe::load(None).unwrap();
    let scenes =
        recipe.scenes().unwrap().into_iter().map(|(path, _)| BaseScene::new(quintet::scene::load(&path).unwrap()));
    let scenes = scenes.collect();
    (recipe, scenes)
}

#[test]
fn no_variant_is_rejected_for_the_generators_own_objects() {
    let (recipe, scenes) = quick_scenes();
    let mut reasons: BTreeMap<&str, u32> = BTreeMap::new();
    let (mut object_redraws, mut camera_redraws, mut moving) = (0, 0, 0);
    for base in &scenes {
        for v in 0..DRAWS {
            let seed = variant::variant_seed(recipe.recipe.seed, &base.scene.name, v);
            match variant::draw(base, &recipe.recipe, seed) {
                Ok(drawn) => {
                    *reasons.entry("accepted").or_default() += 1;
                    let redraws = &drawn.randomization["redraws"];
                    object_redraws += redraws["object_motion"].as_u64().expect("object redraws recorded");
                    camera_redraws += redraws["camera_motion"].as_u64().expect("camera redraws recorded");
                    moving += drawn.objects.iter().filter(|o| o.moving).count();
                }
                Err(rejection) => *reasons.entry(rejection.reason).or_default() += 1,
            }
        }
    }
    eprintln!(
        "{} draws: {reasons:?}; {object_redraws} object and {camera_redraws} camera motion redraws; {moving} moving objects",
        DRAWS as usize * scenes.len()
    );
    assert!(!reasons.contains_key("object_interpenetration"), "{reasons:?}");
    assert!(moving > 0, "added objects still move");
}

#[test]
fn a_draw_is_a_pure_function_of_its_seed() {
    let (recipe, scenes) = quick_scenes();
    for v in 0..4 {
        let seed = variant::variant_seed(recipe.recipe.seed, &scenes[0].scene.name, v);
        let first = variant::draw(&scenes[0], &recipe.recipe, seed);
        let second = variant::draw(&scenes[0], &recipe.recipe, seed);
        match (first, second) {
            (Ok(a), Ok(b)) => assert_eq!(a.randomization, b.randomization),
            (Err(a), Err(b)) => assert_eq!(a, b),
            _ => panic!("variant {v}: one draw was rejected, the other not"),
        }
    }
}
