//! Scenes that move: keyframed transforms for instances, and a wave through the loose
//! triangles (a deforming mesh). [`Scene::at_time`] poses the scene at a time; what each pose
//! costs the trees is the business of the caller ([`arbor_bvh::Updater`] for a binary tree,
//! a rebuilt top level for instances).

use arbor_bvh::{Aabb, Instance, Triangle, Vec3};

use super::{Scene, SceneError, Transform};

/// A wave rippling out from a point across the ground plane (x, z): each vertex rises by
/// `a(t) * sin(2 pi (r / wavelength - t / period))`, `r` its distance from `center` in
/// that plane, so the mesh keeps its vertices' order and only their heights change. The
/// height `a(t)` swells from 0 to `amplitude` over the first `swell` seconds (at once when
/// `swell` is 0), so the mesh starts at rest and deforms more and more.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Wave {
    pub amplitude: f32,
    pub wavelength: f32,
    /// Seconds for a crest to travel one wavelength.
    pub period: f32,
    pub center: Vec3,
    /// Seconds over which the wave swells to its full height.
    pub swell: f32,
}

impl Wave {
    /// A wave through a mesh of box `b`: `relative` of its largest side high, three crests
    /// across it, one second a period.
    pub fn across(b: &Aabb, relative: f32) -> Wave {
        let size = b.extent().max_element();
        Wave {
            amplitude: relative * size,
            wavelength: size / 3.0,
            period: 1.0,
            center: b.center(),
            swell: 0.0,
        }
    }

    /// `p` displaced at time `t`.
    pub fn displace(&self, p: Vec3, t: f32) -> Vec3 {
        let r = Vec3::new(p.x - self.center.x, 0.0, p.z - self.center.z).length();
        let phase = std::f32::consts::TAU * (r / self.wavelength - t / self.period);
        let height = if self.swell > 0.0 {
            self.amplitude * (t / self.swell).clamp(0.0, 1.0)
        } else {
            self.amplitude
        };
        p + Vec3::Y * (height * phase.sin())
    }
}

/// A transform at times, linearly interpolated between keys (each of scale, rotation in
/// degrees and translation), held at the first and last key outside them.
#[derive(Clone, Debug, PartialEq)]
pub struct Track {
    /// (time in seconds, transform), times strictly increasing.
    keys: Vec<(f32, Transform)>,
}

impl Track {
    /// A track through `keys`; refuses none, unordered or non-finite times.
    pub fn new(keys: Vec<(f32, Transform)>) -> Result<Track, String> {
        if keys.is_empty() {
            return Err("a track needs at least one keyframe".into());
        }
        if keys.iter().any(|(t, _)| !t.is_finite()) {
            return Err("a keyframe time is NaN or infinite".into());
        }
        if keys.windows(2).any(|w| w[0].0 >= w[1].0) {
            return Err("keyframe times must increase".into());
        }
        Ok(Track { keys })
    }

    /// The transform at time `t`.
    pub fn at(&self, t: f32) -> Transform {
        let k = &self.keys;
        let i = k.partition_point(|(kt, _)| *kt <= t);
        if i == 0 {
            return k[0].1;
        }
        if i == k.len() {
            return k[k.len() - 1].1;
        }
        let ((t0, a), (t1, b)) = (k[i - 1], k[i]);
        let s = (t - t0) / (t1 - t0);
        Transform {
            scale: a.scale.lerp(b.scale, s),
            rotate: a.rotate.lerp(b.rotate, s),
            translate: a.translate.lerp(b.translate, s),
        }
    }
}

/// How a scene moves.
#[derive(Clone, Debug, Default, PartialEq)]
pub struct Animation {
    /// The wave through the loose triangles, if they deform.
    pub wave: Option<Wave>,
    /// The loose triangles at rest (the wave displaces these, not the last pose).
    pub rest: Vec<Triangle>,
    /// Each instance's track (`None`: it stays where it is), by instance id.
    pub tracks: Vec<Option<Track>>,
}

impl Animation {
    /// Whether anything moves.
    pub fn moves(&self) -> bool {
        self.wave.is_some() || self.tracks.iter().any(Option::is_some)
    }
}

impl Scene {
    /// Make the loose triangles ripple with `wave` (the deforming mesh of an animation).
    pub fn set_wave(&mut self, wave: Wave) {
        let anim = self.animation.get_or_insert_with(Animation::default);
        if anim.wave.is_none() {
            anim.rest = self.geometry.triangles.clone();
        }
        anim.wave = Some(wave);
    }

    /// The scene posed at time `t` (seconds): the wave applied to the loose triangles and
    /// every instance moved along its track; the instanced meshes' trees are shared, not
    /// rebuilt. A scene without animation is returned as it is.
    pub fn at_time(&self, t: f32) -> Result<Scene, SceneError> {
        let mut posed = self.clone();
        let Some(anim) = &self.animation else {
            return Ok(posed);
        };
        if let Some(w) = &anim.wave {
            posed.geometry.triangles = anim
                .rest
                .iter()
                .map(|tri| Triangle {
                    v: tri.v.map(|p| w.displace(p, t)),
                })
                .collect();
        }
        if anim.tracks.iter().any(Option::is_some) {
            let list = self
                .geometry
                .instances
                .instances()
                .iter()
                .zip(&anim.tracks)
                .map(|(inst, track)| match track {
                    Some(tr) => Instance::new(inst.object, tr.at(t).affine()),
                    None => *inst,
                })
                .collect();
            posed.geometry.instances =
                self.geometry.instances.with_instances(list).map_err(|e| {
                    SceneError::BadBuiltin {
                        spec: self.name.clone(),
                        message: format!("at {t} s: {e}"),
                    }
                })?;
        }
        Ok(posed)
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn tracks_interpolate_and_hold_their_ends() {
        let at = |x: f32| Transform {
            translate: Vec3::new(x, 0.0, 0.0),
            ..Transform::IDENTITY
        };
        let track = Track::new(vec![(0.0, at(0.0)), (2.0, at(4.0))]).unwrap();
        assert_eq!(track.at(-1.0), at(0.0));
        assert_eq!(track.at(1.0), at(2.0));
        assert_eq!(track.at(3.0), at(4.0));
        assert!(Track::new(vec![(1.0, at(0.0)), (1.0, at(1.0))]).is_err());
        assert!(Track::new(vec![(f32::NAN, at(0.0))]).is_err());
        assert!(Track::new(Vec::new()).is_err());
    }

    #[test]
    fn a_wave_moves_vertices_up_and_down_only_and_keeps_the_rest_pose() {
        let mut scene = Scene::load("default").unwrap();
        let b = scene.geometry.scene_bounds();
        let rest = scene.geometry.triangles.clone();
        scene.set_wave(Wave::across(&b, 0.05));
        let a = scene.at_time(0.25).unwrap();
        let again = scene.at_time(0.25).unwrap();
        assert_eq!(a.geometry.triangles, again.geometry.triangles);
        let mut moved = 0;
        for (p, q) in rest.iter().zip(&a.geometry.triangles) {
            for k in 0..3 {
                assert_eq!((p.v[k].x, p.v[k].z), (q.v[k].x, q.v[k].z));
                assert!((p.v[k].y - q.v[k].y).abs() <= 0.05 * b.extent().max_element() * 1.001);
                moved += (p.v[k].y != q.v[k].y) as usize;
            }
        }
        assert!(moved > 0);
    }

    #[test]
    fn moving_instances_move_and_keep_their_mesh_trees() {
        let scene = Scene::load("instances:9").unwrap();
        let later = scene.at_time(2.0).unwrap();
        let (a, b) = (&scene.geometry.instances, &later.geometry.instances);
        assert!(std::ptr::eq(&a.bottom_levels()[0], &b.bottom_levels()[0]));
        assert!(a
            .instances()
            .iter()
            .zip(b.instances())
            .all(|(x, y)| x.transform != y.transform));
    }
}
