//! The plane vector the guests' algorithms share: the social player, the planners and the crowd
//! walkers compute with this one type, so a distance means the same bits in each of them.
//!
//! Lengths are `sqrt(x² + y²)` (the IEEE square root: the same bits on every target). The simulator's own
//! `Vec2` (sds-core's `dynamics`) measures with `hypot` instead, which can differ in the last bit:
//! its figures were measured with it, so it stays a type of its own (docs/DESIGN.md, "The
//! shared kernel").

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
    #[inline]
    pub const fn new(x: f64, y: f64) -> Self {
        Self { x, y }
    }

    /// Unit vector pointing along `deg` degrees counter-clockwise from +x.
    #[inline]
    pub fn from_heading(deg: f64) -> Self {
        let r = deg.to_radians();
        Self::new(libm::cos(r), libm::sin(r))
    }

    /// Euclidean length.
    #[inline]
    pub fn length(self) -> f64 {
        // std's `sqrt` is the machine's instruction (`f64.sqrt` in wasm) and libm's a call, for the
        // same IEEE result: with libm's and no `#[inline]`, rrt-mpc spent 10.6% more fuel.
        self.dot(self).sqrt()
    }

    /// Squared length.
    #[inline]
    pub fn length_sq(self) -> f64 {
        self.dot(self)
    }

    /// Distance to `o`.
    #[inline]
    pub fn distance(self, o: Vec2) -> f64 {
        (self - o).length()
    }

    /// Dot product.
    #[inline]
    pub fn dot(self, o: Vec2) -> f64 {
        self.x * o.x + self.y * o.y
    }

    /// z component of the cross product; positive when `o` lies counter-clockwise of `self`.
    #[inline]
    pub fn cross(self, o: Vec2) -> f64 {
        self.x * o.y - self.y * o.x
    }

    /// Heading of the vector in degrees, in [-180, 180].
    #[inline]
    pub fn heading(self) -> f64 {
        libm::atan2(self.y, self.x).to_degrees()
    }

    /// The vector scaled to unit length, or zero when it has none.
    #[inline]
    pub fn normalized(self) -> Vec2 {
        let l = self.length();
        if l > 1e-12 { self * (1.0 / l) } else { Vec2::ZERO }
    }

    /// The vector shortened to at most `max` long.
    #[inline]
    pub fn clamp_length(self, max: f64) -> Vec2 {
        let l = self.length();
        if l > max && l > 0.0 { self * (max / l) } else { self }
    }

    /// The vector turned a quarter turn counter-clockwise (to its left).
    #[inline]
    pub fn perp(self) -> Vec2 {
        Vec2::new(-self.y, self.x)
    }

    /// True when both coordinates are finite.
    #[inline]
    pub fn is_finite(self) -> bool {
        self.x.is_finite() && self.y.is_finite()
    }
}

impl std::ops::Add for Vec2 {
    type Output = Vec2;
    #[inline]
    fn add(self, o: Vec2) -> Vec2 {
        Vec2::new(self.x + o.x, self.y + o.y)
    }
}

impl std::ops::Sub for Vec2 {
    type Output = Vec2;
    #[inline]
    fn sub(self, o: Vec2) -> Vec2 {
        Vec2::new(self.x - o.x, self.y - o.y)
    }
}

impl std::ops::Mul<f64> for Vec2 {
    type Output = Vec2;
    #[inline]
    fn mul(self, k: f64) -> Vec2 {
        Vec2::new(self.x * k, self.y * k)
    }
}

impl std::ops::Neg for Vec2 {
    type Output = Vec2;
    #[inline]
    fn neg(self) -> Vec2 {
        Vec2::new(-self.x, -self.y)
    }
}
