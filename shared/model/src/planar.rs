//! Planar spatial algebra for motion in the x–z plane.
//!
//! A planar spatial *motion* vector is `(ω, vx, vz)`: the angular rate about −y (rad/s,
//! counter-clockwise when x points right and z up) and the velocity (m/s) of the body point
//! that is at the reference point at this instant. A planar spatial *force* is
//! `(n, fx, fz)`: the moment about −y through the reference point (N·m) and the force (N).
//! These are the x, z and −y-rotation rows of Featherstone's 6-D spatial vectors; for
//! motion that stays in the plane the other three rows are identically zero (motion) or
//! carried by the out-of-plane constraint (force) and never enter the equations.

use nalgebra::{Matrix3, Vector2, Vector3};

/// `ω ê × p` for the unit axis ê = −y: the in-plane vector p turned a quarter counter-clockwise,
/// scaled by ω.
#[inline]
pub(crate) fn perp(w: f64, p: &Vector2<f64>) -> Vector2<f64> {
    Vector2::new(-w * p.y, w * p.x)
}

/// Motion cross product `v ×ₘ m` (how a motion vector fixed in a body moving with `v`
/// changes).
#[inline]
pub(crate) fn cross_motion(v: &Vector3<f64>, m: &Vector3<f64>) -> Vector3<f64> {
    Vector3::new(0.0, -v[0] * m[2] + m[0] * v[2], v[0] * m[1] - m[0] * v[1])
}

/// Force cross product `v ×* f`.
#[inline]
pub(crate) fn cross_force(v: &Vector3<f64>, f: &Vector3<f64>) -> Vector3<f64> {
    Vector3::new(v[1] * f[2] - v[2] * f[1], -v[0] * f[2], v[0] * f[1])
}

/// Rotation of an in-plane vector by the planar angle whose cosine and sine are given.
#[inline]
pub(crate) fn rotate(cs: (f64, f64), p: &Vector2<f64>) -> Vector2<f64> {
    let (c, s) = cs;
    Vector2::new(c * p.x - s * p.y, s * p.x + c * p.y)
}

/// A rigid placement in the plane: first rotate by `angle` (rad, about −y), then translate
/// by `offset` (m, x and z), both expressed in the parent frame.
#[derive(Debug, Clone, Copy, PartialEq)]
pub(crate) struct Placement {
    pub offset: Vector2<f64>,
    pub angle: f64,
}

impl Placement {
    pub const IDENTITY: Self = Self {
        offset: Vector2::new(0.0, 0.0),
        angle: 0.0,
    };

    /// `self ∘ child`: the placement of a frame given relative to `self`'s frame.
    pub fn then(&self, child: &Placement) -> Placement {
        Placement {
            offset: self.offset + rotate(self.angle.sin_cos_pair(), &child.offset),
            angle: self.angle + child.angle,
        }
    }

    /// A point given in this frame, expressed in the parent frame.
    pub fn apply(&self, p: &Vector2<f64>) -> Vector2<f64> {
        self.offset + rotate(self.angle.sin_cos_pair(), p)
    }
}

/// `(cos, sin)` in the order [`rotate`] takes them.
pub(crate) trait SinCosPair {
    fn sin_cos_pair(self) -> (f64, f64);
}

impl SinCosPair for f64 {
    #[inline]
    fn sin_cos_pair(self) -> (f64, f64) {
        let (s, c) = self.sin_cos();
        (c, s)
    }
}

/// Planar inertia of one rigid body: mass (kg), centre of mass in the body frame (m, x and
/// z) and the moment of inertia about the axis through the CoM parallel to y (kg·m²).
#[derive(Debug, Clone, Copy, PartialEq)]
pub(crate) struct BodyInertia {
    pub mass: f64,
    pub com: Vector2<f64>,
    pub iyy: f64,
}

impl BodyInertia {
    pub const ZERO: Self = Self {
        mass: 0.0,
        com: Vector2::new(0.0, 0.0),
        iyy: 0.0,
    };

    /// The sum of two inertias given in the same frame (parallel-axis theorem).
    pub fn merged(&self, other: &BodyInertia) -> BodyInertia {
        let mass = self.mass + other.mass;
        if mass <= 0.0 {
            return BodyInertia::ZERO;
        }
        let com = (self.com * self.mass + other.com * other.mass) / mass;
        let iyy = self.iyy
            + self.mass * (self.com - com).norm_squared()
            + other.iyy
            + other.mass * (other.com - com).norm_squared();
        BodyInertia { mass, com, iyy }
    }

    /// The same inertia seen from a parent frame in which this body's frame has placement `x`
    /// (a rotation about y leaves `iyy` unchanged).
    pub fn placed(&self, x: &Placement) -> BodyInertia {
        BodyInertia {
            mass: self.mass,
            com: x.apply(&self.com),
            iyy: self.iyy,
        }
    }

    /// The 3×3 planar spatial inertia about the reference point, for a body whose CoM is at
    /// `c` relative to that point. Derived from the momentum: with the CoM velocity
    /// `v_c = v + ω ê × c`, `h = m v_c` and `L = I_c ω + c × h`.
    pub fn spatial(&self, c: &Vector2<f64>) -> Matrix3<f64> {
        let m = self.mass;
        Matrix3::new(
            self.iyy + m * c.norm_squared(),
            -m * c.y,
            m * c.x,
            -m * c.y,
            m,
            0.0,
            m * c.x,
            0.0,
            m,
        )
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    // The planar operators are the −y / x / z rows of the 3-D formulas; check them against
    // explicit 3-D cross products (axis ê = −y).

    /// 2-D cross product (−y component of the 3-D cross product of in-plane vectors).
    fn cross2(a: &Vector2<f64>, b: &Vector2<f64>) -> f64 {
        a.x * b.y - a.y * b.x
    }

    #[test]
    fn motion_and_force_cross_products_match_3d() {
        // 6-D: (angular; linear) with angular = ω ê.
        let e = nalgebra::Vector3::new(0.0, -1.0, 0.0);
        let six = |m: &Vector3<f64>| (e * m[0], nalgebra::Vector3::new(m[1], 0.0, m[2]));
        let v = Vector3::new(0.7, -1.1, 0.4);
        let m = Vector3::new(-0.3, 0.5, 2.0);
        let (vw, vl) = six(&v);
        let (mw, ml) = six(&m);
        // v ×ₘ m = (ω × ω_m, ω × m_l + v_l × ω_m)
        let lin = vw.cross(&ml) + vl.cross(&mw);
        let ang = vw.cross(&mw);
        let got = cross_motion(&v, &m);
        assert!(ang.norm() < 1e-15 && got[0] == 0.0);
        assert!((got[1] - lin.x).abs() < 1e-15 && (got[2] - lin.z).abs() < 1e-15);
        // v ×* f = (ω × n + v_l × f_l, ω × f_l)
        let (fw, fl) = six(&m);
        let ang = vw.cross(&fw) + vl.cross(&fl);
        let lin = vw.cross(&fl);
        let got = cross_force(&v, &m);
        assert!((got[0] - ang.dot(&e)).abs() < 1e-15);
        assert!((got[1] - lin.x).abs() < 1e-15 && (got[2] - lin.z).abs() < 1e-15);
    }
    fn to3(p: &Vector2<f64>) -> nalgebra::Vector3<f64> {
        nalgebra::Vector3::new(p.x, 0.0, p.y)
    }

    #[test]
    fn perp_and_cross2_match_3d_cross_products() {
        let e = nalgebra::Vector3::new(0.0, -1.0, 0.0);
        let p = Vector2::new(0.3, -0.7);
        let f = Vector2::new(-2.0, 5.0);
        let w = 1.7;
        let q = (e * w).cross(&to3(&p));
        assert!((perp(w, &p) - Vector2::new(q.x, q.z)).norm() < 1e-15);
        assert!((cross2(&p, &f) - to3(&p).cross(&to3(&f)).dot(&e)).abs() < 1e-15);
    }

    #[test]
    fn spatial_inertia_gives_kinetic_energy_of_the_body() {
        let b = BodyInertia {
            mass: 2.0,
            com: Vector2::new(0.1, -0.3),
            iyy: 0.05,
        };
        let c = Vector2::new(0.4, -0.2);
        let v = Vector3::new(1.3, -0.4, 0.9);
        let vc = Vector2::new(v[1], v[2]) + perp(v[0], &c);
        let t = 0.5 * b.mass * vc.norm_squared() + 0.5 * b.iyy * v[0] * v[0];
        assert!((0.5 * v.dot(&(b.spatial(&c) * v)) - t).abs() < 1e-14);
    }

    #[test]
    fn merging_keeps_mass_and_first_moment() {
        let a = BodyInertia {
            mass: 1.0,
            com: Vector2::new(0.0, 0.0),
            iyy: 0.1,
        };
        let b = BodyInertia {
            mass: 3.0,
            com: Vector2::new(0.4, 0.0),
            iyy: 0.2,
        };
        let m = a.merged(&b);
        assert_eq!(m.mass, 4.0);
        assert!((m.com - Vector2::new(0.3, 0.0)).norm() < 1e-15);
        // 0.1 + 0.2 + 1·0.3² + 3·0.1²
        assert!((m.iyy - 0.42).abs() < 1e-15);
    }
}
