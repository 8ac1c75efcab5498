//! pygame 2.6's rasterisers, pixel for pixel: filled polygons, thick lines, filled circles and
//! antialiased lines (`src_c/draw.c`), plus pymunk_override's fat segment built from them
//! (`docs/reference/gym-pusht.md` §8).
//!
//! Every primitive draws into a [`Target`], which decides what a pixel is (here a palette index of
//! the 512 × 512 canvas) and which rows it keeps; coordinates are pygame's integers, clipping is
//! pygame's (to the 512 × 512 surface).

/// Side of pygame's surface (gym-pusht's `pygame.Surface((512, 512))`).
pub(crate) const SIDE: i32 = 512;

/// Where the primitives draw: horizontal spans and single pixels of one colour, and antialiased
/// blends. Coordinates handed to a target are already clipped to the surface.
pub(crate) trait Target {
    /// Paints `x0..=x1` of row `y` (`0 ≤ x0 ≤ x1 < 512`, `0 ≤ y < 512`).
    fn span(&mut self, y: i32, x0: i32, x1: i32, colour: u8);
    /// Blends `rgb` over pixel `(x, y)` with weight `brightness` (pygame's `get_antialiased_color`
    /// with `blend = 1`).
    fn blend(&mut self, x: i32, y: i32, rgb: [u8; 3], brightness: f32);
    /// Whether row `y` is kept (primitives skip the work of rows that are not).
    fn wants_row(&self, y: i32) -> bool;
}

/// Python's `round()` of a float to an int: ties to even.
#[inline]
pub(crate) fn py_round(v: f64) -> i32 {
    v.round_ties_even() as i32
}

/// `drawhorzlineclipbounding`: a span between `x1` and `x2` in either order, clipped.
#[inline]
pub(crate) fn hline<T: Target>(t: &mut T, x1: i32, y: i32, x2: i32, colour: u8) {
    if !(0..SIDE).contains(&y) {
        return;
    }
    let (a, b) = if x2 < x1 { (x2, x1) } else { (x1, x2) };
    let (a, b) = (a.max(0), b.min(SIDE - 1));
    if b < 0 || a >= SIDE || a > b {
        return;
    }
    t.span(y, a, b, colour);
}

/// `draw_fillpoly`: pygame's scanline fill of a polygon given by integer vertices (any order, the
/// closing vertex may repeat the first). At most 8 vertices.
pub(crate) fn fill_polygon<T: Target>(t: &mut T, pts: &[[i32; 2]], colour: u8) {
    let n = pts.len();
    debug_assert!((1..=8).contains(&n));
    let (mut miny, mut maxy) = (pts[0][1], pts[0][1]);
    for p in &pts[1..] {
        miny = miny.min(p[1]);
        maxy = maxy.max(p[1]);
    }
    if miny == maxy {
        // A polygon one pixel high: one span over the x range.
        let minx = pts.iter().map(|p| p[0]).min().unwrap_or(0);
        let maxx = pts.iter().map(|p| p[0]).max().unwrap_or(0);
        hline(t, minx, miny, maxx, colour);
        return;
    }
    // The non-horizontal edges, from their upper end (x1, y1) to their lower end (x2, y2).
    let mut edges = [[0.0f64; 4]; 8];
    let mut n_edges = 0;
    for i in 0..n {
        let prev = if i == 0 { n - 1 } else { i - 1 };
        let (p, q) = (pts[prev], pts[i]);
        let (a, b) = match p[1].cmp(&q[1]) {
            std::cmp::Ordering::Less => (p, q),
            std::cmp::Ordering::Greater => (q, p),
            std::cmp::Ordering::Equal => continue,
        };
        edges[n_edges] = [a[0], a[1], b[0], b[1]].map(f64::from);
        n_edges += 1;
    }
    let edges = &edges[..n_edges];
    let bottom = f64::from(maxy);
    let mut xs = [0i32; 8];
    for y in miny.max(0)..=maxy.min(SIDE - 1) {
        if !t.wants_row(y) {
            continue;
        }
        let yf = f64::from(y);
        let mut k = 0;
        for &[x1, y1, x2, y2] in edges {
            if (yf >= y1 && yf < y2) || (y == maxy && y2 == bottom) {
                // C's `(int)` truncates toward zero.
                xs[k] = ((yf - y1) * (x2 - x1) / (y2 - y1) + x1) as i32;
                k += 1;
            }
        }
        let xs = &mut xs[..k];
        xs.sort_unstable();
        for pair in xs.chunks_exact(2) {
            hline(t, pair[0], y, pair[1], colour);
        }
    }
    // Horizontal edges strictly between the top and bottom rows (a lower border the scan misses).
    for i in 0..n {
        let prev = if i == 0 { n - 1 } else { i - 1 };
        let y = pts[i][1];
        if miny < y && pts[prev][1] == y && y < maxy && t.wants_row(y) {
            hline(t, pts[i][0], y, pts[prev][0], colour);
        }
    }
}

/// `draw_circle_filled`: pygame's midpoint disk of `radius` around `(x0, y0)`.
pub(crate) fn fill_circle<T: Target>(t: &mut T, x0: i32, y0: i32, radius: i32, colour: u8) {
    if radius < 1 {
        return;
    }
    let mut f = 1 - radius;
    let mut ddf_x = 0;
    let mut ddf_y = -2 * radius;
    let mut x = 0;
    let mut y = radius;
    while x < y {
        if f >= 0 {
            y -= 1;
            ddf_y += 2;
            f += ddf_y;
        }
        x += 1;
        ddf_x += 2;
        f += ddf_x + 1;
        if f >= 0 {
            hline(t, x0 - x, y0 + y - 1, x0 + x - 1, colour);
            hline(t, x0 - x, y0 - y, x0 + x - 1, colour);
        }
        hline(t, x0 - y, y0 + x - 1, x0 + y - 1, colour);
        hline(t, x0 - y, y0 - x, x0 + y - 1, colour);
    }
}

/// `clip_line`: Liang–Barsky clipping of an integer segment to the surface; `None` when outside.
fn clip_line(x1: i32, y1: i32, x2: i32, y2: i32) -> Option<[i32; 4]> {
    let p1 = x1 - x2;
    let p2 = -p1;
    let p3 = y1 - y2;
    let p4 = -p3;
    let q1 = x1;
    let q2 = SIDE - x1;
    let q3 = y1;
    let q4 = SIDE - y1;
    if (p1 == 0 && q1 < 0) || (p2 == 0 && q2 < 0) || (p3 == 0 && q3 < 0) || (p4 == 0 && q4 < 0) {
        return None;
    }
    let (mut nmax, mut pmin) = (0.0f64, 1.0f64);
    for (p, qa, qb, pb) in [(p1, q1, q2, p2), (p3, q3, q4, p4)] {
        if p != 0 {
            let r1 = f64::from(qa) / f64::from(p);
            let r2 = f64::from(qb) / f64::from(pb);
            let (lo, hi) = if p < 0 { (r1, r2) } else { (r2, r1) };
            if lo > nmax {
                nmax = lo;
            }
            if hi < pmin {
                pmin = hi;
            }
        }
    }
    if nmax > pmin {
        return None;
    }
    // C's `(int)(v ± 0.5)`: round half away from zero.
    let r = |v: f64| (if v < 0.0 { v - 0.5 } else { v + 0.5 }) as i32;
    Some([
        x1 + r(f64::from(p2) * nmax),
        y1 + r(f64::from(p4) * nmax),
        x1 + r(f64::from(p2) * pmin),
        y1 + r(f64::from(p4) * pmin),
    ])
}

#[inline]
fn inside(x: i32, y: i32) -> bool {
    (0..SIDE).contains(&x) && (0..SIDE).contains(&y)
}

#[inline]
fn sign(x: i32, y: i32) -> i32 {
    if x > 0 {
        1
    } else if x < 0 {
        -1
    } else {
        y
    }
}

/// `draw_line_width` for `width ≥ 2`: a Bresenham walk that paints `width` pixels across the line
/// at each step (horizontally for steep lines, vertically otherwise).
pub(crate) fn thick_line<T: Target>(
    t: &mut T,
    x1: i32,
    y1: i32,
    x2: i32,
    y2: i32,
    width: i32,
    colour: u8,
) {
    debug_assert!(width >= 2);
    let (end_x, end_y) = (x2, y2);
    let xinc = (x1 - x2).abs() <= (y1 - y2).abs();
    let dx = (x2 - x1).abs();
    let sx = if x1 < x2 { 1 } else { -1 };
    let dy = (y2 - y1).abs();
    let sy = if y1 < y2 { 1 } else { -1 };
    let mut err = (if dx > dy { dx } else { -dy }) / 2;
    let Some([mut x1, mut y1, x2, y2]) = clip_line(x1, y1, x2, y2) else {
        return;
    };
    let (mut lt, mut rb) = if xinc {
        (x1 - (width - 1) / 2, x1 + width / 2)
    } else {
        (y1 - (width - 1) / 2, y1 + width / 2)
    };
    let column = |t: &mut T, x: i32, lt: i32, rb: i32| {
        if (0..SIDE).contains(&x) {
            for y in lt.max(0)..=rb.min(SIDE - 1) {
                t.span(y, x, x, colour);
            }
        }
    };
    while sign(x1 - x2, sx) != sx || sign(y1 - y2, sy) != sy {
        if xinc {
            hline(t, lt, y1, rb, colour);
        } else {
            column(t, x1, lt, rb);
        }
        let e2 = err;
        if e2 > -dx {
            err -= dy;
            x1 += sx;
            if xinc {
                lt += sx;
                rb += sx;
            }
        }
        if e2 < dy {
            err += dx;
            y1 += sy;
            if !xinc {
                lt += sy;
                rb += sy;
            }
        }
    }
    if xinc {
        while y1 != end_y && (inside(lt, y1) || inside(rb, y1)) {
            hline(t, lt, y1, rb, colour);
            let e2 = err;
            if e2 > -dx {
                // (pygame also steps x1, which this walk no longer reads)
                err -= dy;
                lt += sx;
                rb += sx;
            }
            if e2 < dy {
                err += dx;
                y1 += sy;
            }
        }
        hline(t, lt, y1, rb, colour);
    } else {
        while x1 != end_x && (inside(x1, lt) || inside(x1, rb)) {
            column(t, x1, lt, rb);
            let e2 = err;
            if e2 > -dx {
                err -= dy;
                x1 += sx;
            }
            if e2 < dy {
                // (pygame also steps y1, which this walk no longer reads)
                err += dx;
                lt += sy;
                rb += sy;
            }
        }
        column(t, x1, lt, rb);
    }
}

/// Radius of every fat segment Push-T draws (walls and block outlines; pymunk_override forces 2
/// for polygon outlines, the walls are segments of radius 2).
pub(crate) const FAT_RADIUS: f64 = 2.0;

/// pymunk_override's `draw_fat_segment` at radius 2: a 4-px pygame line between the rounded ends,
/// a quadrilateral offset by the pygame-rounded `(|dy|, |dx|)·2/len` (unsigned, as written there)
/// and a disk of radius 2 at each end.
pub(crate) fn fat_segment<T: Target>(t: &mut T, a: [f64; 2], b: [f64; 2], colour: u8) {
    let p1 = [py_round(a[0]), py_round(a[1])];
    let p2 = [py_round(b[0]), py_round(b[1])];
    // `round(max(1, radius * 2))`.
    thick_line(
        t,
        p1[0],
        p1[1],
        p2[0],
        p2[1],
        py_round(FAT_RADIUS * 2.0),
        colour,
    );
    let o = [(p2[1] - p1[1]).abs(), (p2[0] - p1[0]).abs()];
    if o == [0, 0] {
        return;
    }
    let s = FAT_RADIUS / f64::from(o[0] * o[0] + o[1] * o[1]).sqrt();
    let o = [py_round(f64::from(o[0]) * s), py_round(f64::from(o[1]) * s)];
    let quad = [
        [p1[0] - o[0], p1[1] - o[1]],
        [p1[0] + o[0], p1[1] + o[1]],
        [p2[0] + o[0], p2[1] + o[1]],
        [p2[0] - o[0], p2[1] - o[1]],
    ];
    fill_polygon(t, &quad, colour);
    let r = py_round(FAT_RADIUS);
    fill_circle(t, p1[0], p1[1], r, colour);
    fill_circle(t, p2[0], p2[1], r, colour);
}

/// `draw_aaline` with `blend = 1`: pygame's Wu-style antialiased line between float endpoints, in
/// `f32` as pygame computes it.
pub(crate) fn aaline<T: Target>(t: &mut T, from: [f32; 2], to: [f32; 2], rgb: [u8; 3]) {
    let put = |t: &mut T, x: i32, y: i32, b: f32| {
        if inside(x, y) && t.wants_row(y) {
            t.blend(x, y, rgb, b);
        }
    };
    let (mut fx, mut fy, mut tx, mut ty) = (from[0], from[1], to[0], to[1]);
    let mut dx = tx - fx;
    let mut dy = ty - fy;
    if f64::from(dx).abs() < 0.0001 && f64::from(dy).abs() < 0.0001 {
        let (x, y) = ((f64::from(fx) + 0.5).floor(), (f64::from(fy) + 0.5).floor());
        put(t, x as i32, y as i32, 1.0);
        return;
    }
    let (mut cl, mut cr, mut ct, mut cb) = (-1.0f32, 512.0f32, -1.0f32, 512.0f32);
    let steep = dx.abs() < dy.abs();
    if steep {
        std::mem::swap(&mut fx, &mut fy);
        std::mem::swap(&mut tx, &mut ty);
        std::mem::swap(&mut dx, &mut dy);
        std::mem::swap(&mut cl, &mut ct);
        std::mem::swap(&mut cr, &mut cb);
    }
    if dx < 0.0 {
        std::mem::swap(&mut fx, &mut tx);
        std::mem::swap(&mut fy, &mut ty);
        dx = -dx;
        dy = -dy;
    }
    if tx <= cl || fx >= cr {
        return;
    }
    let gradient = dy / dx;
    if fx < cl {
        fy += gradient * (cl - fx);
        fx = cl;
    }
    if tx > cr {
        ty += gradient * (cr - tx);
        tx = cr;
    }
    if gradient > 0.0 {
        if ty <= ct || fy >= cb {
            return;
        }
        if fy < ct {
            fx += (ct - fy) / gradient;
            fy = ct;
        }
        if ty > cb {
            tx += (cb - ty) / gradient;
            ty = cb;
        }
    } else {
        if fy <= ct || ty >= cb {
            return;
        }
        if ty < ct {
            tx += (ct - ty) / gradient;
            ty = ct;
        }
        if fy > cb {
            fx += (cb - fy) / gradient;
            fy = cb;
        }
    }
    // One pixel down, so that `as i32` rounds down; pixels are drawn one higher.
    fy += 1.0;
    ty += 1.0;
    // (x, y) of a pixel in the line's frame, swapped back for steep lines.
    let at = |u: i32, v: i32| if steep { (v, u) } else { (u, v) };
    let mut x_start = fx as i32;
    let mut intersect = fy + gradient * (x_start as f32 - fx);
    if tx > cl + 1.0 {
        let y_end = intersect;
        let gap = 1.0 + x_start as f32 - fx;
        let b = y_end - (y_end as i32) as f32;
        let (u, v) = (x_start, y_end as i32);
        if ((y_end as i32) as f32) < y_end {
            let (x, y) = at(u, v);
            put(t, x, y, b * gap);
        }
        let (x, y) = at(u, v - 1);
        put(t, x, y, (1.0 - b) * gap);
        intersect += gradient;
        x_start += 1;
    }
    let x_end = tx.ceil() as i32;
    if fx < cr - 1.0 {
        let y_end = ty + gradient * (x_end as f32 - tx);
        let gap = 1.0 - x_end as f32 + tx;
        let b = y_end - (y_end as i32) as f32;
        let (u, v) = (x_end, y_end as i32);
        if ((y_end as i32) as f32) < y_end {
            let (x, y) = at(u, v);
            put(t, x, y, b * gap);
        }
        let (x, y) = at(u, v - 1);
        put(t, x, y, (1.0 - b) * gap);
    }
    for u in x_start..x_end {
        let v = intersect as i32;
        let b = 1.0 - intersect + v as f32;
        let (x, y) = at(u, v - 1);
        put(t, x, y, b);
        if (v as f32) < intersect {
            let (x, y) = at(u, v);
            put(t, x, y, 1.0 - b);
        }
        intersect += gradient;
    }
}
