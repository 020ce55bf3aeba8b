//! Cameras that frame a set of world rectangles: one straight down, one oblique.

use super::Rect;

/// Width over height of the snapshots we render and of the views we describe.
pub(super) const SNAPSHOT_ASPECT: f64 = 4.0 / 3.0;

/// Vertical field of view of the perspective camera, degrees. BCF 2.1 allows only 45–60.
const FIELD_OF_VIEW: f64 = 60.0;

/// Space left around the focus, as a share of its size (and at least this many metres).
const MARGIN_SHARE: f64 = 0.25;
const MARGIN_MIN_M: f64 = 10.0;

/// A BCF camera in world coordinates (metres).
#[derive(Clone, Debug, PartialEq)]
pub(super) enum Camera {
    /// Looking straight down; `scale` is the visible height of the view in metres.
    Orthogonal {
        eye: [f64; 3],
        direction: [f64; 3],
        up: [f64; 3],
        scale: f64,
        aspect: f64,
    },
    /// An oblique view from the south-west; `fov` is the vertical field of view in degrees.
    Perspective {
        eye: [f64; 3],
        direction: [f64; 3],
        up: [f64; 3],
        fov: f64,
        aspect: f64,
    },
}

/// The region a topic is about, with room around it.
pub(super) struct Framing {
    center: [f64; 3],
    width: f64,
    height: f64,
    aspect: f64,
}

impl Framing {
    /// Frames the union of `rects` at elevation `z`, for views of width/height `aspect`.
    /// `rects` must be non-empty (checked by the caller).
    pub(super) fn of(rects: &[Rect], z: f64, aspect: f64) -> Framing {
        let mut min = [f64::INFINITY; 2];
        let mut max = [f64::NEG_INFINITY; 2];
        for r in rects {
            for axis in 0..2 {
                min[axis] = min[axis].min(r.min[axis]).min(r.max[axis]);
                max[axis] = max[axis].max(r.min[axis]).max(r.max[axis]);
            }
        }
        let margin = |size: f64| (size * MARGIN_SHARE).max(MARGIN_MIN_M);
        let (w, h) = (max[0] - min[0], max[1] - min[1]);
        Framing {
            center: [(min[0] + max[0]) / 2.0, (min[1] + max[1]) / 2.0, z],
            width: w + 2.0 * margin(w),
            height: h + 2.0 * margin(h),
            aspect,
        }
    }

    /// The visible height needed so that both the width and the height fit.
    fn visible_height(&self) -> f64 {
        self.height.max(self.width / self.aspect)
    }

    /// A top-down orthogonal camera: north up, the whole focus in view.
    pub(super) fn orthogonal(&self) -> Camera {
        let [x, y, z] = self.center;
        let scale = self.visible_height();
        Camera::Orthogonal {
            // Far enough above anything on a site; orthogonal views do not depend on the distance.
            eye: [x, y, z + scale.max(100.0)],
            direction: [0.0, 0.0, -1.0],
            up: [0.0, 1.0, 0.0],
            scale,
            aspect: self.aspect,
        }
    }

    /// A perspective camera from the south-west, 35° above the horizon, focus filling the view.
    pub(super) fn perspective(&self) -> Camera {
        let half_fov = (FIELD_OF_VIEW / 2.0).to_radians();
        let distance = (self.visible_height() / 2.0) / half_fov.tan();
        let elevation = 35f64.to_radians();
        let heading = 45f64.to_radians(); // from the south-west, looking north-east
        let direction = [
            heading.sin() * elevation.cos(),
            heading.cos() * elevation.cos(),
            -elevation.sin(),
        ];
        let eye = [
            self.center[0] - direction[0] * distance,
            self.center[1] - direction[1] * distance,
            self.center[2] - direction[2] * distance,
        ];
        // Up is the world Z axis made perpendicular to the viewing direction.
        let dot = direction[2];
        let up = normalise([
            -dot * direction[0],
            -dot * direction[1],
            1.0 - dot * direction[2],
        ]);
        Camera::Perspective {
            eye,
            direction,
            up,
            fov: FIELD_OF_VIEW,
            aspect: self.aspect,
        }
    }
}

fn normalise(v: [f64; 3]) -> [f64; 3] {
    let length = (v[0] * v[0] + v[1] * v[1] + v[2] * v[2]).sqrt();
    [v[0] / length, v[1] / length, v[2] / length]
}

#[cfg(test)]
mod tests {
    use super::*;

    fn dot(a: [f64; 3], b: [f64; 3]) -> f64 {
        a[0] * b[0] + a[1] * b[1] + a[2] * b[2]
    }

    #[test]
    fn orthogonal_camera_looks_down_at_the_centre_and_fits_the_focus() {
        let rects = [
            Rect {
                min: [100.0, 200.0],
                max: [110.0, 210.0],
            },
            Rect {
                min: [130.0, 200.0],
                max: [140.0, 210.0],
            },
        ];
        let Camera::Orthogonal {
            eye,
            direction,
            up,
            scale,
            aspect,
        } = Framing::of(&rects, 5.0, 2.0).orthogonal()
        else {
            panic!("expected an orthogonal camera");
        };
        assert_eq!((eye[0], eye[1]), (120.0, 205.0));
        assert!(eye[2] > 5.0);
        assert_eq!(direction, [0.0, 0.0, -1.0]);
        assert_eq!(dot(direction, up), 0.0);
        // 40 m wide + 2 × 10 m margin = 60 m; at aspect 2 that needs a visible height of 30 m.
        assert_eq!(aspect, 2.0);
        assert!((scale - 30.0).abs() < 1e-9, "{scale}");
    }

    #[test]
    fn perspective_camera_aims_at_the_focus_with_an_orthogonal_up_vector() {
        let rects = [Rect {
            min: [0.0, 0.0],
            max: [50.0, 50.0],
        }];
        let Camera::Perspective {
            eye,
            direction,
            up,
            fov,
            ..
        } = Framing::of(&rects, 0.0, 1.0).perspective()
        else {
            panic!("expected a perspective camera");
        };
        assert!((45.0..=60.0).contains(&fov));
        assert!(dot(direction, up).abs() < 1e-12);
        assert!(
            (dot(up, up) - 1.0).abs() < 1e-12 && (dot(direction, direction) - 1.0).abs() < 1e-12
        );
        assert!(up[2] > 0.0, "the view must not be upside down");
        // Following the direction from the eye reaches the centre of the focus at ground level.
        let t = -eye[2] / direction[2];
        let hit = [eye[0] + t * direction[0], eye[1] + t * direction[1]];
        assert!(
            (hit[0] - 25.0).abs() < 1e-9 && (hit[1] - 25.0).abs() < 1e-9,
            "{hit:?}"
        );
        assert!(
            eye[0] < 25.0 && eye[1] < 25.0,
            "the eye is south-west of the focus"
        );
    }
}
