//! Regenerates the operator-effort table in `docs/operator-effort.md` (between the
//! `<!-- table:begin -->` and `<!-- table:end -->` markers), or prints it with `--print`.

use std::path::PathBuf;

use grasp_bench::table::{markdown, run_task};
use grasp_bench::task::{TaskKind, arms, task};

const BEGIN: &str = "<!-- table:begin -->";
const END: &str = "<!-- table:end -->";

fn main() -> Result<(), Box<dyn std::error::Error>> {
    let print = std::env::args().any(|a| a == "--print");
    if std::env::args().any(|a| a == "--contact-cost") {
        contact_cost();
        return Ok(());
    }
    // The table is made with the emulator's sensor noise on (the RCS controls on its state
    // estimate, docs/sensing.md); `--no-sensor-noise` turns the noise off.
    let noise = !std::env::args().any(|a| a == "--no-sensor-noise");
    // `--only ARM_PREFIX TASK_PREFIX POLICY_PREFIX`: one episode (with GRASP_TRACE=1 to trace).
    let args: Vec<String> = std::env::args().collect();
    let only = args
        .iter()
        .position(|a| a == "--only")
        .map(|i| args[i + 1..].to_vec());
    let mut rows = Vec::new();
    for (label, toml) in arms() {
        for kind in TaskKind::ALL {
            let t = task(&label, &toml, kind)?;
            if let Some(o) = &only
                && (!label.starts_with(o[0].as_str()) || !kind.name().starts_with(o[1].as_str()))
            {
                continue;
            }
            let r = run_task(&t, only.as_ref().map(|o| o[2].as_str()), noise)?;
            for row in &r {
                eprintln!(
                    "{} / {} / {}: {:?}",
                    row.arm,
                    row.task.name(),
                    row.policy,
                    row.metrics
                );
            }
            rows.extend(r);
        }
    }
    let table = markdown(&rows);
    if print {
        print!("{table}");
        return Ok(());
    }
    let path = PathBuf::from(env!("CARGO_MANIFEST_DIR")).join("../../docs/operator-effort.md");
    let doc = std::fs::read_to_string(&path)
        .map_err(|e| format!("cannot read {}: {e}", path.display()))?;
    let (Some(b), Some(e)) = (doc.find(BEGIN), doc.find(END)) else {
        return Err(format!("{}: markers {BEGIN} / {END} not found", path.display()).into());
    };
    let new = format!("{}{BEGIN}\n{table}{}", &doc[..b], &doc[e..]);
    std::fs::write(&path, new).map_err(|e| format!("cannot write {}: {e}", path.display()))?;
    eprintln!("wrote {}", path.display());
    Ok(())
}

/// Prints the cost of one tick's contact computation: 4 discs against a 16-section arm
/// (a measuring command, not a test: the machine's load varies).
fn contact_cost() {
    use octarm_kin::PlanarShape;
    use octarm_kin::contact::{Disc, SectionContact, disc_contact};
    let shapes: Vec<PlanarShape> = (0..16)
        .map(|i| PlanarShape {
            length_m: 0.25,
            signed_curvature_per_m: 0.5 + 0.2 * f64::from(i),
        })
        .collect();
    let discs = [
        Disc::new(0.3, 1.0, 0.2),
        Disc::new(-0.5, 2.0, 0.4),
        Disc::new(1.0, 2.5, 0.3),
        Disc::new(0.0, 3.5, 0.1),
    ]
    .map(|d| d.expect("disc"));
    let far = discs.map(|d| Disc {
        centre_x_m: d.centre_x_m + 10.0,
        ..d
    });
    for (what, discs) in [("touching the arm", discs), ("clear of the arm", far)] {
        let mut per = [SectionContact::default(); 16];
        let rounds = 20_000u32;
        let mut touching = 0;
        let t0 = std::time::Instant::now();
        for _ in 0..rounds {
            for d in &discs {
                let c = disc_contact(std::hint::black_box(&shapes), d, 0.01, &mut per)
                    .expect("contact");
                touching += c.touching.count_ones();
            }
        }
        let per_tick = t0.elapsed() / rounds;
        println!(
            "contact, 4 discs x 16 sections, {what}: {per_tick:?} per tick ({} section contacts per tick)",
            touching / rounds
        );
    }
}
