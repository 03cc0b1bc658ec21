//! Small geometry helpers on the interface types, so agents need no maths crate.

use crate::{Action, Goal, Motion, Pose, Rect, UnicycleAction, Vec2, wrap_degrees};

impl Vec2 {
    /// Builds a vector.
    pub const fn new(x: f64, y: f64) -> Self {
        Self { x, y }
    }

    /// Euclidean length.
    pub fn length(self) -> f64 {
        self.x.hypot(self.y)
    }

    /// Distance to `other`.
    pub fn distance(self, other: Vec2) -> f64 {
        (other - self).length()
    }

    /// Direction of the vector in degrees, counter-clockwise from +x, in [-180, 180].
    pub fn heading(self) -> f64 {
        self.y.atan2(self.x).to_degrees()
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

impl Pose {
    /// The position part of the pose.
    pub fn position(&self) -> Vec2 {
        Vec2::new(self.x, self.y)
    }

    /// Signed turn in degrees, in [-180, 180), that would face the pose towards `target`.
    pub fn bearing_to(&self, target: Vec2) -> f64 {
        wrap_degrees((target - self.position()).heading() - self.theta)
    }
}

impl Rect {
    /// The centre of the rectangle.
    pub fn center(&self) -> Vec2 {
        Vec2::new((self.min.x + self.max.x) / 2.0, (self.min.y + self.max.y) / 2.0)
    }

    /// True when `p` lies inside or on the rectangle.
    pub fn contains(&self, p: Vec2) -> bool {
        p.x >= self.min.x && p.x <= self.max.x && p.y >= self.min.y && p.y <= self.max.y
    }
}

impl Goal {
    /// The target position for gem and point goals; `None` for isolate and socialize.
    pub fn target(&self) -> Option<Vec2> {
        self.target
    }
}

impl Action {
    /// The unicycle pair of this action, if it is a unicycle action.
    pub fn as_unicycle(&self) -> Option<(f64, f64)> {
        match self.motion {
            Motion::Unicycle(UnicycleAction { v_p, v_r }) => Some((v_p, v_r)),
            Motion::Grid(_) => None,
        }
    }
}

/// Clamps a value into the unicycle action range [-2, 2].
pub fn clamp_action(v: f64) -> f64 {
    v.clamp(-crate::ACTION_LIMIT, crate::ACTION_LIMIT)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn bearing_turns_the_short_way() {
        let pose = Pose { x: 0.0, y: 0.0, theta: 170.0 };
        assert_eq!(pose.bearing_to(Vec2::new(-1.0, -0.0001)).round(), 10.0);
    }
}
