//! Drawing an episode without a terminal: the game's frame as text (the `sds watch` screen,
//! rendered into a ratatui buffer), and an RGB image of walls, gems, trails and agents.

use std::collections::VecDeque;

use ratatui::buffer::Buffer;
use ratatui::layout::Rect;
use ratatui::widgets::Widget;
use sds_core::dynamics::Vec2;
use sds_core::episode::Episode;
use sds_core::map::GemColor;
use sds_core::world::Role;
use sds_game::app::{App, Mode};

/// The watch screen of `episode` at `width` × `height` cells, one line per row.
pub fn ansi(episode: &Episode, trails: &[VecDeque<Vec2>], title: &str, width: u16, height: u16) -> String {
    // The app owns its episode; a copy without controllers only draws.
    let mut app = App::new(Mode::Watch, title.to_string(), episode.clone(), Vec::new());
    app.show_trails = trails.iter().any(|t| !t.is_empty());
    app.show_log = false;
    app.trails = trails.to_vec();
    let area = Rect::new(0, 0, width, height);
    let mut buf = Buffer::empty(area);
    (&app).render(area, &mut buf);
    let mut out = String::with_capacity(usize::from(width + 1) * usize::from(height));
    for y in 0..height {
        for x in 0..width {
            out.push_str(buf[(x, y)].symbol());
        }
        out.push('\n');
    }
    out
}

/// Colours of the image.
const BACKGROUND: [u8; 3] = [250, 250, 245];
const WALL: [u8; 3] = [60, 60, 70];
const GHOST: [u8; 3] = [170, 170, 180];
const LIVE: [u8; 3] = [40, 110, 200];
const LEARNER: [u8; 3] = [220, 60, 40];

fn gem_colour(c: GemColor) -> [u8; 3] {
    match c {
        GemColor::Blue => [30, 80, 230],
        GemColor::Green => [30, 170, 60],
        GemColor::Red => [210, 30, 30],
    }
}

/// A row-major RGB image, `scale` pixels per world px, y up in the world and down in the image.
struct Image {
    w: usize,
    h: usize,
    scale: f64,
    world_h: f64,
    px: Vec<u8>,
}

impl Image {
    fn put(&mut self, x: i64, y: i64, c: [u8; 3], alpha: f64) {
        if x < 0 || y < 0 || x as usize >= self.w || y as usize >= self.h {
            return;
        }
        let i = 3 * (y as usize * self.w + x as usize);
        for (k, &ck) in c.iter().enumerate() {
            let old = f64::from(self.px[i + k]);
            #[expect(clippy::cast_possible_truncation, clippy::cast_sign_loss, reason = "a blend of two bytes")]
            let v = (old + (f64::from(ck) - old) * alpha).round() as u8;
            self.px[i + k] = v;
        }
    }

    /// Image coordinates of world point `p`.
    fn at(&self, p: Vec2) -> (f64, f64) {
        (p.x * self.scale, (self.world_h - p.y) * self.scale)
    }

    fn rect(&mut self, min: Vec2, max: Vec2, c: [u8; 3]) {
        let (x0, y1) = self.at(min);
        let (x1, y0) = self.at(max);
        #[expect(clippy::cast_possible_truncation, reason = "pixel coordinates")]
        for y in y0.floor() as i64..y1.ceil() as i64 {
            for x in x0.floor() as i64..x1.ceil() as i64 {
                self.put(x, y, c, 1.0);
            }
        }
    }

    fn disc(&mut self, centre: Vec2, r: f64, c: [u8; 3], alpha: f64) {
        let (cx, cy) = self.at(centre);
        let rr = (r * self.scale).max(1.0);
        #[expect(clippy::cast_possible_truncation, reason = "pixel coordinates")]
        for y in (cy - rr).floor() as i64..=(cy + rr).ceil() as i64 {
            for x in (cx - rr).floor() as i64..=(cx + rr).ceil() as i64 {
                let (dx, dy) = (x as f64 + 0.5 - cx, y as f64 + 0.5 - cy);
                if dx * dx + dy * dy <= rr * rr {
                    self.put(x, y, c, alpha);
                }
            }
        }
    }
}

/// The world as an RGB image of `scale` pixels per world px: `(height, width, bytes)`.
pub fn rgb(episode: &Episode, trails: &[VecDeque<Vec2>], learners: &[usize], scale: f64) -> (usize, usize, Vec<u8>) {
    let map = &episode.world.map();
    #[expect(clippy::cast_possible_truncation, clippy::cast_sign_loss, reason = "image sizes from a bounded map")]
    let (w, h) = ((map.width * scale).round().max(1.0) as usize, (map.height * scale).round().max(1.0) as usize);
    let mut img = Image { w, h, scale, world_h: map.height, px: BACKGROUND.repeat(w * h) };
    for wall in &map.walls {
        img.rect(wall.min, wall.max, WALL);
    }
    for gem in &map.gems {
        img.disc(gem.position, gem.radius, gem_colour(gem.color), 1.0);
    }
    let colour = |role: Role| match role {
        Role::Ghost { .. } => GHOST,
        Role::Live { slot } if learners.contains(&slot) => LEARNER,
        Role::Live { .. } => LIVE,
    };
    for (body, trail) in episode.world.bodies().iter().zip(trails) {
        let c = colour(body.role);
        for p in trail {
            img.disc(*p, 0.8, c, 0.35);
        }
    }
    for body in episode.world.bodies().iter().filter(|b| b.present) {
        let c = colour(body.role);
        img.disc(body.pose.position(), body.radius, c, 1.0);
        // A heading tick: a dark dot towards where the agent faces.
        let t = body.pose.theta.to_radians();
        let nose = body.pose.position() + Vec2::new(t.cos(), t.sin()) * (0.7 * body.radius);
        img.disc(nose, 0.25 * body.radius, [20, 20, 20], 1.0);
    }
    (h, w, img.px)
}
