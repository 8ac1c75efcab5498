//! `policy serve` input: raw bytes on stdin through the library's whole serve loop, with sessions
//! that live across the lines of one input, small limits so that every limit is reachable.

use eval::rollouts::policy::{ChunkPolicy, ScriptedPixelPolicy, ScriptedPolicy};
use eval::rollouts::serve::{ServeLimits, ServeParams, Server, serve_lines};
use eval::rollouts::spec::{RunConfig, SelectorSpec};

/// The limits of the harness's server (small, so eviction and the batch limit are reached).
pub const LIMITS: ServeLimits = ServeLimits {
    max_line_bytes: 2048,
    max_batch: 3,
    max_sessions: 4,
    max_samples: 8,
};

/// A TV-BID server (it needs the weak samples and keeps a history) over `policy`: the scripted pusher,
/// or its pixel form fed simulator states.
fn server_of<P: ChunkPolicy>(limits: ServeLimits, policy: P) -> Server<P> {
    let params = ServeParams {
        config: RunConfig {
            ah: 2,
            noise: 0.0,
            selector: SelectorSpec::TvBid { s: 1.0, bins: 12 },
            temperature: None,
        },
        selector: bid::Params::default(),
        n_samples: 4,
        temperature: 1.0,
        seed: 7,
        limits,
    };
    Server::new(params, policy.clone(), policy).expect("valid server settings")
}

/// Serves `data` as stdin to a keypoint server and to a pixel one (requests with `states`); checks one
/// JSON answer line per request line and the session bound.
pub fn serve(data: &[u8]) {
    serve_with(server_of(LIMITS, ScriptedPolicy::default()), data);
    serve_with(server_of(LIMITS, ScriptedPixelPolicy::default()), data);
}

fn serve_with<P: ChunkPolicy>(mut server: Server<P>, data: &[u8]) {
    let mut out = Vec::new();
    let summary = serve_lines(&mut server, data, &mut out, &mut |_| {}).expect("reading a slice");
    assert!(server.live_sessions() <= LIMITS.max_sessions);
    let answers: Vec<&[u8]> = out.split(|&b| b == b'\n').collect();
    assert_eq!(
        answers.last(),
        Some(&&b""[..]),
        "answers end with a newline"
    );
    let answers = &answers[..answers.len() - 1];
    assert_eq!(answers.len(), request_lines(data, LIMITS.max_line_bytes));
    assert_eq!(answers.len(), summary.requests);
    for a in answers {
        let v: serde_json::Value = serde_json::from_slice(a).expect("an answer is JSON");
        let keys: Vec<&String> = v
            .as_object()
            .expect("an answer is an object")
            .keys()
            .collect();
        assert!(
            matches!(
                keys.first().map(|k| k.as_str()),
                Some("chunk" | "chunks" | "batch" | "error")
            ),
            "answer {v}"
        );
    }
}

/// The request lines of `data`: pieces between newlines that are over the limit or not blank.
pub fn request_lines(data: &[u8], max: usize) -> usize {
    let mut pieces: Vec<&[u8]> = data.split(|&b| b == b'\n').collect();
    if pieces.last().is_some_and(|p| p.is_empty()) {
        pieces.pop();
    }
    pieces
        .iter()
        .filter(|p| {
            let p = p.strip_suffix(b"\r").unwrap_or(p);
            p.len() > max || !p.iter().all(u8::is_ascii_whitespace)
        })
        .count()
}
