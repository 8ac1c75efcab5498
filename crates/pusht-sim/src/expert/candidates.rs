//! Push candidates in the block frame: where to touch the T and in which direction to push.
//!
//! Contact points lie every `contact_spacing` px along the 8 outline edges, each shifted at random
//! inside its cell (`contact_jitter`). The pre-contact point is `agent radius + contact_gap` px out
//! along the edge's outward normal; points whose disk there would touch the T elsewhere (next to the
//! two concave corners under the bar) are dropped. Each point gets one push per `push_angles` offset
//! from the inward normal, each offset jittered by up to `angle_jitter`.

use super::params::ExpertParams;
use super::shape::{OUTLINE, signed_distance};
use super::vec2::{axpy, dot, rotate, scale, sub, unit};
use crate::geometry::AGENT_RADIUS;
use rand::{Rng, RngExt};

/// One push candidate, in local (block-frame) coordinates.
#[derive(Clone, Copy, Debug, PartialEq)]
pub(crate) struct Candidate {
    /// Where the agent's centre waits before the push.
    pub precontact: [f64; 2],
    /// Unit push direction.
    pub dir: [f64; 2],
    /// The outline edge the contact is on (`0..8`, the order of `OUTLINE`).
    pub edge: usize,
}

/// Fills `out` with this plan's candidates (jittered from `rng`).
pub(crate) fn candidates<R: Rng + ?Sized>(p: &ExpertParams, rng: &mut R, out: &mut Vec<Candidate>) {
    out.clear();
    let standoff = AGENT_RADIUS + p.contact_gap;
    for i in 0..OUTLINE.len() {
        let (a, b) = (OUTLINE[i], OUTLINE[(i + 1) % OUTLINE.len()]);
        let e = sub(b, a);
        let len = dot(e, e).sqrt();
        let Some(u) = unit(e) else { continue };
        // The outward normal is the side of the edge where the T is not.
        let mut n = [u[1], -u[0]];
        let mid = axpy(a, 0.5 * len, u);
        if signed_distance(axpy(mid, 1.0, n)) < 0.0 {
            n = scale(n, -1.0);
        }
        let count = (len / p.contact_spacing).round().max(1.0) as usize;
        let cell = len / count as f64;
        for j in 0..count {
            let shift = p.contact_jitter * (rng.random::<f64>() - 0.5);
            let t = ((j as f64 + 0.5 + shift) * cell).clamp(0.0, len);
            let contact = axpy(a, t, u);
            let precontact = axpy(contact, standoff, n);
            if signed_distance(precontact) < standoff - 1e-6 {
                continue;
            }
            let inward = scale(n, -1.0);
            for &offset in &p.push_angles {
                let jitter = p.angle_jitter * (2.0 * rng.random::<f64>() - 1.0);
                out.push(Candidate {
                    precontact,
                    dir: rotate(inward, offset + jitter),
                    edge: i,
                });
            }
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use rand::SeedableRng;
    use rand_chacha::ChaCha8Rng;

    #[test]
    fn candidates_stand_off_the_t_and_push_into_it() {
        let p = ExpertParams::default();
        let mut out = Vec::new();
        candidates(&p, &mut ChaCha8Rng::seed_from_u64(1), &mut out);
        assert!(out.len() > 40, "{}", out.len());
        for c in &out {
            let sd = signed_distance(c.precontact);
            assert!(sd >= 15.0 + p.contact_gap - 1e-6, "{c:?}");
            // Pushing along `dir` gets closer to the T.
            assert!(
                signed_distance(axpy(c.precontact, 3.0, c.dir)) < sd,
                "{c:?}"
            );
        }
        // The concave corners drop the contact points right next to them.
        assert!(out.iter().all(|c| !(c.precontact[0].abs() < 30.0 && (30.0..45.0).contains(&c.precontact[1]))));
    }
}
