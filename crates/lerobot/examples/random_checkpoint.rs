//! Writes a seeded random checkpoint folder of LeRobot's Push-T VQ-BeT (full size) for the parity
//! script (`scripts/lerobot_parity.py`), the benchmarks and `cargo xtask eval --policy lerobot:DIR`.
//!
//! `cargo run --release -p lerobot-vqbet --example random_checkpoint -- DIR [--seed N] [--layout 2024|0.4]`

use lerobot_vqbet::config::{Config, Layout};

fn main() -> Result<(), Box<dyn std::error::Error>> {
    let mut args = std::env::args().skip(1);
    let dir = std::path::PathBuf::from(
        args.next()
            .ok_or("usage: random_checkpoint DIR [--seed N] [--layout 2024|0.4]")?,
    );
    let (mut seed, mut layout) = (2024u64, Layout::V04);
    while let Some(a) = args.next() {
        let v = args.next().ok_or(format!("{a} needs a value"))?;
        match a.as_str() {
            "--seed" => seed = v.parse()?,
            "--layout" if v == "2024" => layout = Layout::Y2024,
            "--layout" if v == "0.4" => layout = Layout::V04,
            _ => return Err(format!("unknown argument {a} {v}").into()),
        }
    }
    lerobot_vqbet::random::write_folder(&dir, &Config::pusht(layout), seed)?;
    eprintln!("wrote {} ({layout:?} layout, seed {seed})", dir.display());
    Ok(())
}
