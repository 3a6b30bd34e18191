use glam::Vec3;

use crate::{Aabb, BuildError, BuildInput, BuildOptions, BuilderKind, Bvh, SahCosts};

fn input_of_points(points: &[Vec3], half: f32) -> BuildInput {
    BuildInput::new(
        points
            .iter()
            .map(|&p| Aabb::new(p - half, p + half))
            .collect(),
        points.to_vec(),
    )
    .unwrap()
}

fn check(input: &BuildInput, builder: BuilderKind) -> Bvh {
    let bvh = Bvh::build(input, &BuildOptions::new(builder));
    bvh.validate(&input.boxes).unwrap();
    bvh
}

#[test]
fn zero_and_one_primitive() {
    for &b in BuilderKind::ALL {
        let empty = check(&BuildInput::default(), b);
        assert!(empty.nodes.is_empty());
        let one = check(&input_of_points(&[Vec3::ONE], 0.5), b);
        assert_eq!(one.nodes.len(), 1);
        assert!(one.nodes[0].is_leaf());
    }
}

#[test]
fn coincident_centroids_terminate_with_small_leaves() {
    // The reference tracer recursed forever when all centroids coincide.
    let pts = vec![Vec3::new(1.0, 2.0, 3.0); 1000];
    for &b in BuilderKind::ALL {
        let bvh = check(&input_of_points(&pts, 0.5), b);
        let s = bvh.stats(SahCosts::default());
        assert!(s.max_leaf <= 8, "{b}: leaf of {}", s.max_leaf);
        // Insertion sees every place as equally good and stacks the primitives into a chain;
        // the layout's depth bound cuts the chain off and balances the rest.
        let limit = if b == BuilderKind::Insertion {
            64 + 12
        } else {
            20
        };
        assert!(s.depth <= limit, "{b}: depth {}", s.depth);
    }
}

#[test]
fn tied_axes_and_flat_scenes() {
    // Points on a square grid in the z = 0 plane: x and y extents tie, z is flat.
    let pts: Vec<Vec3> = (0..32)
        .flat_map(|i| (0..32).map(move |j| Vec3::new(i as f32, j as f32, 0.0)))
        .collect();
    for &b in BuilderKind::ALL {
        let flat = input_of_points(&pts, 0.0);
        let bvh = check(&flat, b);
        assert!(bvh.stats(SahCosts::default()).max_leaf <= 8);
    }
}

#[test]
fn huge_and_tiny_coordinates() {
    let mut pts: Vec<Vec3> = (0..200).map(|i| Vec3::splat(i as f32 * 1e-30)).collect();
    pts.extend((0..200).map(|i| Vec3::new(1e30 - i as f32 * 1e24, -1e30, 3.0)));
    for &b in BuilderKind::ALL {
        check(&input_of_points(&pts, 0.0), b);
    }
}

#[test]
fn boxes_whose_area_overflows_a_float() {
    // Found by fuzzing (fuzz/regressions/builders/sweep-area-overflows.bin): boxes 1e30 wide
    // have an infinite area, no split has a finite SAH cost, and the sweep builder copied
    // an empty order into the primitives.
    let mut boxes = Vec::new();
    for i in 0..30 {
        let p = Vec3::new(i as f32, (i % 3) as f32, 2.5);
        let q = if i % 3 == 0 { p } else { p + Vec3::splat(1e30) };
        boxes.push(Aabb::new(p, q));
    }
    boxes.push(Aabb::new(Vec3::splat(-3.4e38), Vec3::splat(3.4e38)));
    let centroids = boxes.iter().map(|b| b.center()).collect();
    let input = BuildInput::new(boxes, centroids).unwrap();
    for &b in BuilderKind::ALL {
        for leaf in [1, 3, 8] {
            let options = BuildOptions {
                max_leaf_size: leaf,
                ..BuildOptions::new(b)
            };
            Bvh::build(&input, &options).validate(&input.boxes).unwrap();
        }
    }
}

#[test]
fn same_tree_whatever_the_thread_count() {
    // More primitives than one chunk of the parallel passes (input, bounds, compaction) and
    // than the parallel binning threshold, so both paths are compared.
    let pts: Vec<Vec3> = (0..70000)
        .map(|i| {
            let f = i as f32;
            Vec3::new(
                (f * 0.618).fract(),
                (f * 0.414).fract(),
                (f * 0.732).fract(),
            )
        })
        .collect();
    let input = input_of_points(&pts, 0.001);
    for &b in BuilderKind::ALL {
        let one = rayon::ThreadPoolBuilder::new()
            .num_threads(1)
            .build()
            .unwrap()
            .install(|| Bvh::build(&input, &BuildOptions::new(b)));
        let four = rayon::ThreadPoolBuilder::new()
            .num_threads(4)
            .build()
            .unwrap()
            .install(|| Bvh::build(&input, &BuildOptions::new(b)));
        four.validate(&input.boxes).unwrap();
        assert_eq!(one, four, "{b}");
    }
}

#[test]
fn the_first_bad_primitive_is_named_however_the_check_is_split() {
    let mut boxes = vec![Aabb::new(Vec3::ZERO, Vec3::ONE); 100_000];
    let mut centroids = vec![Vec3::splat(0.5); 100_000];
    boxes[90_000] = Aabb::EMPTY;
    centroids[70_000].y = f32::NAN;
    boxes[40_001].max.x = f32::INFINITY;
    for threads in [1, 4] {
        let err = rayon::ThreadPoolBuilder::new()
            .num_threads(threads)
            .build()
            .unwrap()
            .install(|| BuildInput::new(boxes.clone(), centroids.clone()));
        assert!(
            matches!(err, Err(BuildError::NonFiniteBox { index: 40_001, .. })),
            "{threads} threads: {err:?}"
        );
    }
}

#[test]
fn non_finite_boxes_are_refused() {
    let nan = Aabb::new(Vec3::new(f32::NAN, 0.0, 0.0), Vec3::ONE);
    let err = BuildInput::new(vec![Aabb::from_point(Vec3::ZERO), nan], vec![Vec3::ZERO; 2]);
    assert!(matches!(
        err,
        Err(BuildError::NonFiniteBox { index: 1, .. })
    ));
    let inf = Aabb::new(Vec3::ZERO, Vec3::splat(f32::INFINITY));
    assert!(BuildInput::new(vec![inf], vec![Vec3::ZERO]).is_err());
    assert!(BuildInput::new(vec![Aabb::EMPTY], vec![Vec3::ZERO]).is_err());
}

#[test]
fn unknown_builder_names_the_known_ones() {
    let e = "fast".parse::<BuilderKind>().unwrap_err();
    assert!(e.contains("midpoint"), "{e}");
    assert_eq!("midpoint".parse::<BuilderKind>(), Ok(BuilderKind::Midpoint));
}

#[test]
fn every_builder_puts_sibling_pairs_on_one_cache_line() {
    // Siblings at an odd `first` share a line of `Nodes`; at an even one they would straddle
    // two, and every visit of their parent would read both.
    let mut rng = crate::SplitMix64::new(7);
    let pts: Vec<Vec3> = (0..3000)
        .map(|_| Vec3::new(rng.next_f32(), rng.next_f32(), rng.next_f32()) * 100.0)
        .collect();
    let input = input_of_points(&pts, 0.7);
    for &b in BuilderKind::ALL {
        let bvh = check(&input, b);
        for (i, n) in bvh.nodes.iter().enumerate() {
            if !n.is_leaf() {
                assert!(
                    n.first % 2 == 1,
                    "{b}: node {i} has its children at {}",
                    n.first
                );
                let a = &bvh.nodes[n.first as usize] as *const _ as usize;
                assert_eq!(a % 64, 0, "{b}: node {i}'s children start mid-line");
            }
        }
    }
}

#[test]
fn a_tree_for_a_wide_one_leaves_ranges_of_three_whole_and_only_for_it() {
    // Points in a jittered grid: every range splits somewhere, so the binary tree has inner
    // nodes over two and three primitives, and the tree made for a wide one has none.
    let mut rng = crate::SplitMix64::new(3);
    let pts: Vec<Vec3> = (0..4000)
        .map(|i| {
            Vec3::new((i % 20) as f32, (i / 20 % 20) as f32, (i / 400) as f32) + rng.next_f32()
        })
        .collect();
    let mesh = crate::TriangleMesh::new(
        pts.iter()
            .map(|&p| crate::Triangle::new(p, p + Vec3::X * 0.3, p + Vec3::Y * 0.3))
            .collect(),
    );
    let input = BuildInput::from_primitives(&mesh).unwrap();
    let sizes = |bvh: &Bvh| {
        // Primitives under each node, children after parents.
        let mut under = vec![0u32; bvh.nodes.len()];
        for i in (0..bvh.nodes.len()).rev() {
            let n = &bvh.nodes[i];
            under[i] = if n.is_leaf() {
                n.count
            } else {
                under[n.first as usize] + under[n.first as usize + 1]
            };
        }
        (0..bvh.nodes.len())
            .filter(|&i| !bvh.nodes[i].is_leaf())
            .map(|i| under[i])
            .min()
            .unwrap()
    };
    for kind in [BuilderKind::Sah, BuilderKind::Lbvh] {
        let options = BuildOptions::new(kind);
        let binary = Bvh::build_primitives(&mesh, &options).unwrap();
        binary.validate(&input.boxes).unwrap();
        assert_eq!(sizes(&binary), 2, "{kind}: the binary tree splits pairs");
        let for_wide = Bvh::build_primitives_for_wide(&mesh, &options).unwrap();
        for_wide.validate(&input.boxes).unwrap();
        assert!(
            sizes(&for_wide) >= 4,
            "{kind}: an inner node over {}",
            sizes(&for_wide)
        );
        assert!(for_wide.stats(SahCosts::default()).max_leaf <= options.max_leaf_size);
    }
    // Other builders build the same tree either way.
    let ploc = BuildOptions::new(BuilderKind::Ploc);
    assert_eq!(
        Bvh::build_primitives(&mesh, &ploc).unwrap(),
        Bvh::build_primitives_for_wide(&mesh, &ploc).unwrap()
    );
}

#[test]
fn every_builder_names_the_first_bad_primitive_as_the_input_check_does() {
    // The top-down builders read primitives straight into their references, and `lbvh`
    // into its codes and boxes; where one is bad they must refuse it as
    // `BuildInput::from_primitives` does.
    let t = |o: Vec3| crate::Triangle::new(o, o + Vec3::X, o + Vec3::Y);
    let mut triangles: Vec<crate::Triangle> = (0..50_000)
        .map(|i| t(Vec3::splat(i as f32 * 1e-3)))
        .collect();
    triangles[30_000].v[1].z = f32::NAN;
    triangles[20_001].v[2].x = f32::INFINITY;
    let mesh = crate::TriangleMesh::new(triangles);
    let want = BuildInput::from_primitives(&mesh).map(|_| ());
    assert!(
        matches!(want, Err(BuildError::NonFiniteBox { index: 20_001, .. })),
        "{want:?}"
    );
    // (Compared as messages: the box holds NaN, which equals nothing.)
    let want = want.map_err(|e| e.to_string());
    for &kind in BuilderKind::ALL {
        for threads in [1, 2] {
            let got = rayon::ThreadPoolBuilder::new()
                .num_threads(threads)
                .build()
                .unwrap()
                .install(|| Bvh::build_primitives(&mesh, &BuildOptions::new(kind)))
                .map(|_| ())
                .map_err(|e| e.to_string());
            assert_eq!(got, want, "{}, {threads} threads", kind.name());
            let got = Bvh::build_primitives_for_wide(&mesh, &BuildOptions::new(kind))
                .map(|_| ())
                .map_err(|e| e.to_string());
            assert_eq!(got, want, "{} for a wide tree", kind.name());
        }
    }
}
