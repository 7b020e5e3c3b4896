//! The chassis on data layers (issue 13): the paper's obstacle as a measured grid, rough ground,
//! and the layers' life in copies and serialized states.

use super::scenarios::{run_chassis, scenario};
use super::*;
use crate::model::terrain::{GridPlacement, LayerSpec, RoughnessClass};

/// The example grid shipped in ForestryChassis's resources: the paper's obstacle, default
/// parameters (P placement at 0.42 m/s), in world coordinates.
fn obstacle_grid() -> LayerSpec {
    LayerSpec::Grid {
        path: std::path::Path::new(env!("CARGO_MANIFEST_DIR"))
            .join("forestry-chassis/resources/obstacle.asc"),
        placement: GridPlacement::default(),
    }
}

/// A smooth surface touches each penetration once, so the grid is compared with the built-in
/// obstacle under the contact rule that does the same (`tyre.contactRule` = Voronoi); the
/// default literal rule of MODEL.md §6.1 differs from it by its corner artefact (0.47° in P1,
/// docs/chassis-model.md), which is printed.
#[test]
#[cfg_attr(debug_assertions, ignore = "slow in debug builds; run with --release")]
fn the_papers_obstacle_as_a_grid_gives_p1s_peak_within_0_05_degree() {
    let mut built_in = scenario(0.42, LegMode::Locked, 0.1, DEFAULT_MAX_STEP);
    let literal = run_chassis(&build(&built_in), 0.42, 15.0);
    built_in.contact_rule = crate::model::terrain::ContactRule::Voronoi;
    let polyline = run_chassis(&build(&built_in), 0.42, 15.0);
    let flat_parameters = scenario(0.42, LegMode::Locked, 0.0, DEFAULT_MAX_STEP);
    let on_grid = build(&flat_parameters)
        .with_layers(&[obstacle_grid()])
        .unwrap_or_else(|e| panic!("{e}"));
    let grid = run_chassis(&on_grid, 0.42, 15.0);
    let (a, b) = (
        polyline.peak_pitch.to_degrees(),
        grid.peak_pitch.to_degrees(),
    );
    println!(
        "P1 peak joint pitch: built-in obstacle {a:.4}° (Voronoi rule; {:.4}° with the literal \
         rule), as the grid {b:.4}° (difference {:+.4}°); sub-steps {} / {}",
        literal.peak_pitch.to_degrees(),
        b - a,
        polyline.substeps,
        grid.substeps
    );
    assert!((a - b).abs() < 0.05, "{a} vs {b}");
    // It did climb the grid's obstacle.
    assert!(grid.front_rise.1 > 0.05, "{:?}", grid.front_rise);
}

#[test]
fn layers_are_shared_by_copies_and_rebuilt_from_a_serialized_state() {
    let parameters = ChassisParameters {
        obstacle: flat(),
        ..ChassisParameters::default()
    };
    let chassis = build(&parameters)
        .with_layers(&[
            obstacle_grid(),
            LayerSpec::Rough {
                class: RoughnessClass::None,
                seed: 3,
            },
        ])
        .unwrap_or_else(|e| panic!("{e}"));
    // `None` holds no data and is left out.
    assert_eq!(chassis.ground().layer_specs().count(), 1);
    let copy = chassis.clone();
    assert!(copy.ground().shares_layers_with(chassis.ground()));
    let bytes = postcard::to_stdvec(&chassis).unwrap_or_else(|e| panic!("{e}"));
    // The serialized chassis holds the spec, not the grid's 1402 heights.
    assert!(bytes.len() < 4096, "{} bytes", bytes.len());
    let restored: Chassis = postcard::from_bytes(&bytes).unwrap_or_else(|e| panic!("{e}"));
    assert_eq!(restored, chassis);
    assert!(!restored.ground().shares_layers_with(chassis.ground()));
    let height = |c: &Chassis| c.terrain().height_on(c.ground(), 1.9, 0.0);
    assert!((height(&chassis) - 0.1).abs() < 1e-6 && height(&restored) == height(&chassis));
    assert!(chassis.ground().memory_bytes() > 0);
}

/// A serialized state whose grid file is gone deserializes with the grid unbuilt (NaN, so an
/// unrelocated ground cannot drive) and is relocated to the same grid elsewhere; without a
/// path, or to a different grid, relocation fails (the FMU's `after_deserialize`, C-API test
/// `terrain_state`).
#[test]
fn a_grid_whose_saved_path_is_gone_is_relocated_after_deserialization() {
    let LayerSpec::Grid { path: shipped, .. } = obstacle_grid() else {
        unreachable!("obstacle_grid is a grid")
    };
    let folder = std::env::temp_dir().join(format!("fmu-relocate-{}", std::process::id()));
    std::fs::create_dir_all(&folder).unwrap_or_else(|e| panic!("{e}"));
    let unzipped = folder.join("obstacle.asc");
    std::fs::copy(&shipped, &unzipped).unwrap_or_else(|e| panic!("{e}"));
    let chassis = build(&ChassisParameters {
        obstacle: flat(),
        ..ChassisParameters::default()
    })
    .with_layers(&[LayerSpec::Grid {
        path: unzipped.clone(),
        placement: GridPlacement::default(),
    }])
    .unwrap_or_else(|e| panic!("{e}"));
    let bytes = postcard::to_stdvec(&chassis).unwrap_or_else(|e| panic!("{e}"));
    std::fs::remove_dir_all(&folder).unwrap_or_else(|e| panic!("{e}"));
    let restore = || -> Chassis { postcard::from_bytes(&bytes).unwrap_or_else(|e| panic!("{e}")) };
    let height = |c: &Chassis| c.terrain().height_on(c.ground(), 1.9, 0.0);
    assert!(height(&restore()).is_nan());

    let error = restore()
        .relocate_unbuilt_grid(None)
        .err()
        .unwrap_or_default();
    assert!(
        error.contains("cannot be rebuilt") && error.contains("obstacle.asc"),
        "{error}"
    );
    let flat_grid = std::env::temp_dir().join(format!("fmu-relocate-{}.asc", std::process::id()));
    std::fs::write(
        &flat_grid,
        "ncols 2\nnrows 2\nxllcorner 0\nyllcorner 0\ncellsize 1\n0 0\n0 0\n",
    )
    .unwrap_or_else(|e| panic!("{e}"));
    let error = restore()
        .relocate_unbuilt_grid(Some(&flat_grid))
        .err()
        .unwrap_or_default();
    let _ = std::fs::remove_file(&flat_grid);
    assert!(error.contains("differs"), "{error}");

    let mut relocated = restore();
    relocated
        .relocate_unbuilt_grid(Some(&shipped))
        .unwrap_or_else(|e| panic!("{e}"));
    assert_eq!(height(&relocated).to_bits(), height(&chassis).to_bits());
    assert!((height(&chassis) - 0.1).abs() < 1e-6);
    // The relocated ground records its new path; a second relocation has nothing to do.
    assert!(relocated
        .ground()
        .layer_specs()
        .all(|spec| matches!(spec, LayerSpec::Grid { path, .. } if *path == shipped)));
    assert!(relocated.relocate_unbuilt_grid(None).is_ok());
}

#[test]
fn a_missing_grid_file_is_an_error_naming_it() {
    let missing = LayerSpec::Grid {
        path: "/nonexistent/terrain.asc".into(),
        placement: GridPlacement::default(),
    };
    let error = build(&ChassisParameters::default())
        .with_layers(&[missing])
        .err()
        .unwrap_or_default();
    assert!(error.contains("/nonexistent/terrain.asc"), "{error}");
}

#[test]
#[cfg_attr(debug_assertions, ignore = "slow in debug builds; run with --release")]
fn the_vehicle_starts_on_rough_ground() {
    // Class A is driven on for 5 s at 1 m/s (class D: tests/rough.rs). Class D seed 0 starts
    // from the pose at rest (docs/chassis-model.md, "Initial state on sloped ground"); before
    // the creep Newton was bounded it "found" a creep 22° away from the ground's pose, which the
    // weight check alone let pass.
    for (class, seed) in [
        (RoughnessClass::A, 0),
        (RoughnessClass::D, 0),
        (RoughnessClass::D, 1),
        (RoughnessClass::D, 2),
    ] {
        let chassis = build(&ChassisParameters {
            obstacle: flat(),
            leg_mode: LegMode::Locked,
            ..ChassisParameters::default()
        })
        .with_layers(&[LayerSpec::Rough { class, seed }])
        .unwrap_or_else(|e| panic!("{e}"));
        let inputs = ChassisInputs::driving(1.0);
        let mut state = chassis
            .equilibrium(&inputs)
            .unwrap_or_else(|e| panic!("{class:?} seed {seed}: {e}"));
        let out = outputs(&chassis, &state, &inputs);
        // The tyres carry the weight (a wheel may hang over a hollow).
        let carried: f64 = out.wheels.iter().map(|w| w.normal_force).sum();
        let weight = chassis.mass() * chassis.parameters().gravity;
        assert!(
            (carried / weight - 1.0).abs() < 0.02,
            "{class:?} seed {seed}: {carried}"
        );
        assert!(out.wheels.iter().any(|w| w.ground_height != 0.0));
        // Stably: both sides carry load (not balanced on one side's wheels) and every wheel
        // centre stands a tyre radius (less the deflection) above the ground.
        let side_load = |side: usize| -> f64 {
            out.wheels
                .iter()
                .skip(side)
                .step_by(2)
                .map(|w| w.normal_force)
                .sum()
        };
        assert!(side_load(0) > 0.2 * weight && side_load(1) > 0.2 * weight);
        assert!(out
            .wheels
            .iter()
            .all(|w| w.centre.z - w.ground_height > 0.1));
        if class == RoughnessClass::A {
            chassis
                .advance(&mut state, &inputs, 5.0)
                .unwrap_or_else(|e| panic!("{class:?}: {e}"));
            assert!(outputs(&chassis, &state, &inputs).distance > 4.5);
        }
    }
}
