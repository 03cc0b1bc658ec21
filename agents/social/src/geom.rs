//! Plane geometry the brain needs: vectors, rectangles and degree arithmetic.

/// A point or vector in world pixels (y up).
#[derive(Debug, Clone, Copy, PartialEq, Default)]
pub struct Vec2 {
    /// Horizontal coordinate.
    pub x: f64,
    /// Vertical coordinate, growing north.
    pub y: f64,
}

impl Vec2 {
    /// The zero vector.
    pub const ZERO: Vec2 = Vec2 { x: 0.0, y: 0.0 };

    /// Builds a vector.
    pub const fn new(x: f64, y: f64) -> Self {
        Self { x, y }
    }

    /// Unit vector pointing along `deg` degrees counter-clockwise from +x.
    pub fn from_heading(deg: f64) -> Self {
        let r = deg.to_radians();
        Self::new(libm::cos(r), libm::sin(r))
    }

    /// Euclidean length.
    pub fn length(self) -> f64 {
        libm::sqrt(self.dot(self))
    }

    /// Squared length.
    pub fn length_sq(self) -> f64 {
        self.dot(self)
    }

    /// Distance to `o`.
    pub fn distance(self, o: Vec2) -> f64 {
        (self - o).length()
    }

    /// Dot product.
    pub fn dot(self, o: Vec2) -> f64 {
        self.x * o.x + self.y * o.y
    }

    /// z component of the cross product; positive when `o` lies counter-clockwise of `self`.
    pub fn cross(self, o: Vec2) -> f64 {
        self.x * o.y - self.y * o.x
    }

    /// Heading of the vector in degrees, in [-180, 180].
    pub fn heading(self) -> f64 {
        libm::atan2(self.y, self.x).to_degrees()
    }

    /// The vector scaled to unit length, or zero when it has none.
    pub fn normalized(self) -> Vec2 {
        let l = self.length();
        if l > 1e-12 { self * (1.0 / l) } else { Vec2::ZERO }
    }

    /// The vector shortened to at most `max` long.
    pub fn clamp_length(self, max: f64) -> Vec2 {
        let l = self.length();
        if l > max && l > 0.0 { self * (max / l) } else { self }
    }

    /// The vector turned a quarter turn counter-clockwise (to its left).
    pub fn perp(self) -> Vec2 {
        Vec2::new(-self.y, self.x)
    }

    /// True when both coordinates are finite.
    pub fn is_finite(self) -> bool {
        self.x.is_finite() && self.y.is_finite()
    }
}

impl std::ops::Add for Vec2 {
    type Output = Vec2;
    fn add(self, o: Vec2) -> Vec2 {
        Vec2::new(self.x + o.x, self.y + o.y)
    }
}

impl std::ops::Sub for Vec2 {
    type Output = Vec2;
    fn sub(self, o: Vec2) -> Vec2 {
        Vec2::new(self.x - o.x, self.y - o.y)
    }
}

impl std::ops::Mul<f64> for Vec2 {
    type Output = Vec2;
    fn mul(self, k: f64) -> Vec2 {
        Vec2::new(self.x * k, self.y * k)
    }
}

impl std::ops::Neg for Vec2 {
    type Output = Vec2;
    fn neg(self) -> Vec2 {
        Vec2::new(-self.x, -self.y)
    }
}

/// An axis-aligned rectangle.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Rect {
    /// Lower-left corner.
    pub min: Vec2,
    /// Upper-right corner.
    pub max: Vec2,
}

impl Rect {
    /// Builds a rectangle from its lower-left corner and size.
    pub fn from_xywh(x: f64, y: f64, w: f64, h: f64) -> Self {
        Self { min: Vec2::new(x, y), max: Vec2::new(x + w, y + h) }
    }

    /// True when `p` lies inside or on the border.
    pub fn contains(&self, p: Vec2) -> bool {
        p.x >= self.min.x && p.x <= self.max.x && p.y >= self.min.y && p.y <= self.max.y
    }

    /// Distance from `p` to the rectangle, 0 inside.
    pub fn distance_to(&self, p: Vec2) -> f64 {
        let dx = (self.min.x - p.x).max(0.0).max(p.x - self.max.x);
        let dy = (self.min.y - p.y).max(0.0).max(p.y - self.max.y);
        libm::sqrt(dx * dx + dy * dy)
    }

    /// The point of the rectangle closest to `p`.
    pub fn closest_point(&self, p: Vec2) -> Vec2 {
        Vec2::new(p.x.clamp(self.min.x, self.max.x), p.y.clamp(self.min.y, self.max.y))
    }
}

/// Wraps an angle in degrees into [-180, 180), the way the player was tuned with (see the
/// kernel's note on why it is not the exact wrap yet).
pub use sds_sdk::kernel::wrap_degrees_rounding as wrap_deg;

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn rect_distance_is_zero_inside() {
        let r = Rect::from_xywh(0.0, 0.0, 10.0, 10.0);
        assert_eq!(r.distance_to(Vec2::new(5.0, 5.0)), 0.0);
        assert_eq!(r.distance_to(Vec2::new(13.0, 14.0)), 5.0);
    }
}
