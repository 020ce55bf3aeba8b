//! `grid.png`: one colour-coded map of the grid for a site meeting.
//!
//! Cells are drawn as squares: free cells by roughness (green good, amber normal, red bad;
//! the paper's figure colours), steep cells hatched, unsafe cells tinted violet, the danger
//! penalty as a red heat overlay, obstacles blue, fences black, impassable slopes brown,
//! unknown or outside cells dark grey. Logistic zones are outlined in white with their access
//! cell marked and labelled in a tiny 3×5 bitmap font (labels only where they stay readable:
//! cells of at least 8 px or at most 30 points). A north arrow (true north when the model
//! says, else grid north, marked "GRID N") and a scale bar sit on the map; a legend on the right.

use super::grid::SiteGrid;
use super::layers::Blocked;
use super::rules::Role;

type Rgb = [u8; 3];

const GOOD: Rgb = [110, 190, 90];
const NORMAL: Rgb = [240, 180, 70];
const BAD: Rgb = [215, 70, 55];
const OBSTACLE: Rgb = [45, 90, 200];
const FENCE: Rgb = [25, 25, 25];
const STEEP: Rgb = [125, 70, 30];
const UNKNOWN: Rgb = [70, 70, 70];
const UNSAFE: Rgb = [150, 70, 200];
const DANGER: Rgb = [230, 0, 0];
const WHITE: Rgb = [255, 255, 255];
const BLACK: Rgb = [0, 0, 0];
const PAPER: Rgb = [245, 245, 240];
/// The frame of highlighted cells (a BCF topic's cells): a colour no layer uses.
const HIGHLIGHT: Rgb = [255, 0, 200];

/// A 3×5 glyph: five rows of three bits, top row in the high bits.
fn glyph(c: char) -> u16 {
    let rows: [u8; 5] = match c.to_ascii_uppercase() {
        'A' => [2, 5, 7, 5, 5],
        'B' => [6, 5, 6, 5, 6],
        'C' => [3, 4, 4, 4, 3],
        'D' => [6, 5, 5, 5, 6],
        'E' => [7, 4, 6, 4, 7],
        'F' => [7, 4, 6, 4, 4],
        'G' => [3, 4, 5, 5, 3],
        'H' => [5, 5, 7, 5, 5],
        'I' => [7, 2, 2, 2, 7],
        'J' => [1, 1, 1, 5, 2],
        'K' => [5, 5, 6, 5, 5],
        'L' => [4, 4, 4, 4, 7],
        'M' => [5, 7, 7, 5, 5],
        'N' => [6, 5, 5, 5, 5],
        'O' => [2, 5, 5, 5, 2],
        'P' => [6, 5, 6, 4, 4],
        'Q' => [2, 5, 5, 6, 3],
        'R' => [6, 5, 6, 5, 5],
        'S' => [3, 4, 2, 1, 6],
        'T' => [7, 2, 2, 2, 2],
        'U' => [5, 5, 5, 5, 7],
        'V' => [5, 5, 5, 5, 2],
        'W' => [5, 5, 7, 7, 5],
        'X' => [5, 5, 2, 5, 5],
        'Y' => [5, 5, 2, 2, 2],
        'Z' => [7, 1, 2, 4, 7],
        'Ä' | 'ä' => [5, 2, 5, 7, 5],
        'Ö' | 'ö' => [5, 2, 5, 5, 2],
        'Ü' | 'ü' => [5, 0, 5, 5, 7],
        'ß' => [6, 5, 6, 5, 6],
        '0' => [7, 5, 5, 5, 7],
        '1' => [2, 6, 2, 2, 7],
        '2' => [6, 1, 2, 4, 7],
        '3' => [6, 1, 2, 1, 6],
        '4' => [5, 5, 7, 1, 1],
        '5' => [7, 4, 6, 1, 6],
        '6' => [3, 4, 7, 5, 7],
        '7' => [7, 1, 2, 2, 2],
        '8' => [7, 5, 7, 5, 7],
        '9' => [7, 5, 7, 1, 6],
        '-' => [0, 0, 7, 0, 0],
        '.' => [0, 0, 0, 0, 2],
        ',' => [0, 0, 0, 2, 4],
        ':' => [0, 2, 0, 2, 0],
        '/' => [1, 1, 2, 4, 4],
        '%' => [5, 1, 2, 4, 5],
        '(' => [2, 4, 4, 4, 2],
        ')' => [2, 1, 1, 1, 2],
        '_' => [0, 0, 0, 0, 7],
        '+' => [0, 2, 7, 2, 0],
        '=' => [0, 7, 0, 7, 0],
        ' ' => [0; 5],
        _ => [6, 1, 2, 0, 2],
    };
    rows.iter().fold(0u16, |acc, &r| (acc << 3) | u16::from(r))
}

struct Canvas {
    w: usize,
    h: usize,
    px: Vec<u8>,
}

impl Canvas {
    fn new(w: usize, h: usize) -> Canvas {
        let mut px = Vec::with_capacity(w * h * 3);
        for _ in 0..w * h {
            px.extend_from_slice(&PAPER);
        }
        Canvas { w, h, px }
    }

    fn set(&mut self, x: i64, y: i64, c: Rgb) {
        if x >= 0 && y >= 0 && (x as usize) < self.w && (y as usize) < self.h {
            let k = (y as usize * self.w + x as usize) * 3;
            self.px[k..k + 3].copy_from_slice(&c);
        }
    }

    fn blend(&mut self, x: i64, y: i64, c: Rgb, alpha: f64) {
        if x >= 0 && y >= 0 && (x as usize) < self.w && (y as usize) < self.h {
            let k = (y as usize * self.w + x as usize) * 3;
            for (ch, &v) in c.iter().enumerate() {
                let old = f64::from(self.px[k + ch]);
                self.px[k + ch] = (old + (f64::from(v) - old) * alpha)
                    .round()
                    .clamp(0.0, 255.0) as u8;
            }
        }
    }

    fn fill(&mut self, x0: i64, y0: i64, w: i64, h: i64, c: Rgb) {
        for y in y0..y0 + h {
            for x in x0..x0 + w {
                self.set(x, y, c);
            }
        }
    }

    fn frame(&mut self, x0: i64, y0: i64, w: i64, h: i64, t: i64, c: Rgb) {
        self.fill(x0, y0, w, t, c);
        self.fill(x0, y0 + h - t, w, t, c);
        self.fill(x0, y0, t, h, c);
        self.fill(x0 + w - t, y0, t, h, c);
    }

    fn line(&mut self, a: [f64; 2], b: [f64; 2], t: i64, c: Rgb) {
        let n = ((b[0] - a[0]).abs().max((b[1] - a[1]).abs()).ceil() as usize).max(1);
        for k in 0..=n {
            let f = k as f64 / n as f64;
            let (x, y) = (a[0] + (b[0] - a[0]) * f, a[1] + (b[1] - a[1]) * f);
            self.fill(x.round() as i64 - t / 2, y.round() as i64 - t / 2, t, t, c);
        }
    }

    /// Draws `text` with its top-left at (x, y), each font pixel `s`×`s`; returns the width.
    fn text(&mut self, x: i64, y: i64, s: i64, text: &str, c: Rgb) -> i64 {
        let mut cx = x;
        for ch in text.chars() {
            let g = glyph(ch);
            for row in 0..5 {
                for col in 0..3 {
                    if g >> ((4 - row) * 3 + (2 - col)) & 1 == 1 {
                        self.fill(cx + col * s, y + row * s, s, s, c);
                    }
                }
            }
            cx += 4 * s;
        }
        cx - x
    }

    /// Text on a dark box, for labels over the map.
    fn label(&mut self, x: i64, y: i64, s: i64, text: &str) {
        let w = 4 * s * text.chars().count() as i64 + s;
        self.fill(x - s, y - s, w + s, 7 * s, BLACK);
        self.text(x, y, s, text, WHITE);
    }

    fn png(&self) -> Vec<u8> {
        let mut out = Vec::new();
        {
            let mut enc = png::Encoder::new(&mut out, self.w as u32, self.h as u32);
            enc.set_color(png::ColorType::Rgb);
            enc.set_depth(png::BitDepth::Eight);
            // Encoding an in-memory RGB buffer of the declared size into a Vec cannot fail.
            let mut writer = enc.write_header().expect("PNG header into memory");
            writer
                .write_image_data(&self.px)
                .expect("PNG data of the declared size into memory");
        }
        out
    }
}

/// Renders the grid as a PNG image (bytes).
pub fn render_png(grid: &SiteGrid) -> Vec<u8> {
    render_png_highlighting(grid, &[])
}

/// Renders the grid as a PNG image (bytes) with `cells` (`[i, j]`, outside ones skipped) framed
/// in a colour no layer uses: the snapshot of a BCF topic about those cells.
pub fn render_png_highlighting(grid: &SiteGrid, cells: &[[u32; 2]]) -> Vec<u8> {
    let (gw, gh) = (grid.width as i64, grid.height as i64);
    // Cell size in pixels: the map fits in about 1400 px, each cell at least 2 px.
    let cp = (1400 / gw.max(gh)).clamp(2, 32);
    let s = if cp >= 16 { 2 } else { 1 } + i64::from(gw * cp > 900);
    let margin = 12 * s;
    let legend_w = 112 * s + 20;
    let (map_w, map_h) = (gw * cp, gh * cp);
    let mut c = Canvas::new(
        (map_w + 2 * margin + legend_w) as usize,
        (map_h + 2 * margin + 14 * s) as usize,
    );
    let (mx, my) = (margin, margin);
    let l = &grid.layers;
    let max_danger = l.danger.iter().copied().fold(0.0, f64::max);
    let gentle = l.slope.iter().copied().fold(f64::INFINITY, f64::min);
    let safe = l.safety.iter().copied().fold(f64::INFINITY, f64::min);
    let at = |i: i64, j: i64| (mx + i * cp, my + (gh - 1 - j) * cp);

    for j in 0..gh {
        for i in 0..gw {
            let idx = grid.index(i as usize, j as usize);
            let (x0, y0) = at(i, j);
            let base = match l.blocked[idx] {
                Some(Blocked::OutsideSite | Blocked::NoTerrain) => UNKNOWN,
                Some(Blocked::Obstacle) => OBSTACLE,
                Some(Blocked::Fence) => FENCE,
                Some(Blocked::TooSteep) => STEEP,
                None => {
                    let r = l.roughness[idx];
                    let vals = [1.0, 5.0, 9.0];
                    let k = vals
                        .iter()
                        .enumerate()
                        .min_by(|a, b| (a.1 - r).abs().total_cmp(&(b.1 - r).abs()))
                        .map_or(1, |(k, _)| k);
                    [GOOD, NORMAL, BAD][k]
                }
            };
            c.fill(x0, y0, cp, cp, base);
            if l.blocked[idx].is_none() {
                if l.slope[idx] > gentle {
                    for k in (0..cp).step_by(4) {
                        c.line(
                            [(x0 + k) as f64, (y0 + cp - 1) as f64],
                            [(x0 + cp - 1) as f64, (y0 + k) as f64],
                            1,
                            STEEP,
                        );
                    }
                }
                if l.safety[idx] > safe {
                    for y in y0..y0 + cp {
                        for x in x0..x0 + cp {
                            c.blend(x, y, UNSAFE, 0.35);
                        }
                    }
                }
                if max_danger > 0.0 && l.danger[idx] > 0.0 {
                    let a = 0.15 + 0.6 * (l.danger[idx] / max_danger).sqrt();
                    for y in y0..y0 + cp {
                        for x in x0..x0 + cp {
                            c.blend(x, y, DANGER, a);
                        }
                    }
                }
            }
            if cp >= 6 {
                for k in 0..cp {
                    c.blend(x0 + k, y0, BLACK, 0.12);
                    c.blend(x0, y0 + k, BLACK, 0.12);
                }
            }
        }
    }
    c.frame(mx - 1, my - 1, map_w + 2, map_h + 2, 1, BLACK);
    for &[i, j] in cells {
        if (i as usize) < grid.width && (j as usize) < grid.height {
            let (x0, y0) = at(i64::from(i), i64::from(j));
            c.frame(x0, y0, cp, cp, (cp / 5).max(2), HIGHLIGHT);
        }
    }

    // Logistic points: zone outlines, access cells, labels.
    for p in &grid.points {
        for cell in &p.cells {
            let (x0, y0) = at(i64::from(cell[0]), i64::from(cell[1]));
            c.frame(x0, y0, cp, cp, (cp / 8).max(1), WHITE);
        }
    }
    for p in &grid.points {
        let (x0, y0) = at(i64::from(p.access[0]), i64::from(p.access[1]));
        let inset = cp / 4;
        c.fill(
            x0 + inset,
            y0 + inset,
            (cp - 2 * inset).max(1),
            (cp - 2 * inset).max(1),
            WHITE,
        );
        c.frame(
            x0 + inset,
            y0 + inset,
            (cp - 2 * inset).max(1),
            (cp - 2 * inset).max(1),
            1,
            BLACK,
        );
        let tag = match p.role {
            Role::Gate => "G",
            Role::Loading => "L",
            Role::Unloading => "U",
            Role::Store => "S",
            Role::Crane => "K",
            Role::Parking => "P",
            _ => "?",
        };
        let name: String = p
            .name
            .split(':')
            .next()
            .unwrap_or(&p.name)
            .chars()
            .take(18)
            .collect();
        c.label(x0 + cp + s, y0 + s, s, &format!("{tag} {name}"));
    }

    // North arrow, top right of the map.
    let (north, north_label) = match grid.true_north_deg {
        Some(d) => (d.to_radians(), "N"),
        None => (0.0, "GRID N"),
    };
    let r = (10 * s + cp).min(40 * s) as f64;
    let centre = [
        (mx + map_w - margin) as f64 - r,
        (my + margin) as f64 + r + 6.0 * s as f64,
    ];
    let dir = [-north.sin(), -north.cos()]; // image y points down
    let tip = [centre[0] + dir[0] * r, centre[1] + dir[1] * r];
    let tail = [centre[0] - dir[0] * r, centre[1] - dir[1] * r];
    let side = [dir[1] * r * 0.4, -dir[0] * r * 0.4];
    let barb = [centre[0] + dir[0] * r * 0.2, centre[1] + dir[1] * r * 0.2];
    c.line(tail, tip, s + 1, BLACK);
    c.line(tip, [barb[0] + side[0], barb[1] + side[1]], s + 1, BLACK);
    c.line(tip, [barb[0] - side[0], barb[1] - side[1]], s + 1, BLACK);
    c.label(
        tip[0] as i64 - 2 * s,
        (tip[1] as i64 - 8 * s).max(s),
        s,
        north_label,
    );

    // Scale bar, bottom left under the map: a round length about a quarter of the map.
    let map_m = grid.width as f64 * grid.cell_size;
    let nice = [
        1.0, 2.0, 5.0, 10.0, 20.0, 50.0, 100.0, 200.0, 500.0, 1000.0, 2000.0, 5000.0, 10000.0,
    ];
    let len_m = nice
        .iter()
        .copied()
        .rfind(|&n| n <= map_m / 4.0)
        .unwrap_or(grid.cell_size);
    let len_px = (len_m / grid.cell_size * cp as f64).round() as i64;
    let by = my + map_h + 4 * s;
    c.fill(mx, by, len_px, 2 * s, BLACK);
    c.fill(mx, by - 2 * s, s, 6 * s, BLACK);
    c.fill(mx + len_px - s, by - 2 * s, s, 6 * s, BLACK);
    c.text(
        mx + len_px + 4 * s,
        by - s,
        s,
        &format!("{len_m} M  CELL {} M", grid.cell_size),
        BLACK,
    );

    // Legend.
    let lx = mx + map_w + margin;
    let mut ly = my;
    let entries: [(Rgb, &str); 11] = [
        (GOOD, "GOOD GROUND"),
        (NORMAL, "NORMAL GROUND"),
        (BAD, "BAD GROUND"),
        (OBSTACLE, "OBSTACLE"),
        (FENCE, "FENCE"),
        (STEEP, "TOO STEEP / HATCH STEEP"),
        (UNKNOWN, "OUTSIDE / NO TERRAIN"),
        (UNSAFE, "UNSAFE"),
        (DANGER, "DANGER G3"),
        (WHITE, "ZONE / ACCESS CELL"),
        (BLACK, "G L U S K P = ROLES"),
    ];
    for (colour, text) in entries {
        c.fill(lx, ly, 8 * s, 6 * s, colour);
        c.frame(lx, ly, 8 * s, 6 * s, 1, BLACK);
        c.text(lx + 11 * s, ly + s / 2, s, text, BLACK);
        ly += 10 * s;
    }
    c.png()
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn glyphs_are_distinct_for_letters_and_digits() {
        let chars: Vec<char> = ('A'..='Z').chain('0'..='9').collect();
        let mut seen = std::collections::HashMap::new();
        for ch in chars {
            // O and 0, S and 5, B and 8 share shapes in many 3×5 fonts; ours keeps them apart.
            if let Some(other) = seen.insert(glyph(ch), ch) {
                panic!("{ch} and {other} look the same");
            }
        }
    }

    #[test]
    fn highlighted_cells_are_framed_in_their_own_colour() {
        use crate::site::{ImportOptions, Rules};
        let products = crate::site::grid::tests::open_site();
        let grid =
            SiteGrid::build(&products, &Rules::builtin(), &ImportOptions::default()).unwrap();
        let count = |png: &[u8]| {
            let mut reader = png::Decoder::new(std::io::Cursor::new(png))
                .read_info()
                .unwrap();
            let mut buf = vec![0; reader.output_buffer_size().unwrap()];
            let info = reader.next_frame(&mut buf).unwrap();
            buf[..info.buffer_size()]
                .chunks(3)
                .filter(|px| *px == HIGHLIGHT)
                .count()
        };
        assert_eq!(count(&render_png(&grid)), 0);
        let one = count(&render_png_highlighting(&grid, &[[2, 1]]));
        assert!(one > 0);
        // A second cell adds its own frame; a cell outside the grid adds nothing.
        assert!(count(&render_png_highlighting(&grid, &[[2, 1], [4, 3]])) > one);
        assert_eq!(
            count(&render_png_highlighting(&grid, &[[2, 1], [60, 1]])),
            one
        );
    }

    #[test]
    fn text_draws_the_glyph_bits() {
        let mut c = Canvas::new(8, 6);
        c.text(0, 0, 1, "T", BLACK);
        let dark = |x: usize, y: usize| c.px[(y * 8 + x) * 3] == 0;
        assert!(dark(0, 0) && dark(1, 0) && dark(2, 0) && dark(1, 4));
        assert!(!dark(0, 1) && !dark(2, 4));
    }
}
