//! Regenerates the operator-effort tables in `docs/operator-effort.md` (the emulator's
//! between `<!-- table:begin -->` and `<!-- table:end -->`, the rod plant's object-motion
//! table between `<!-- rod-table:begin -->` and `<!-- rod-table:end -->`), or prints them
//! with `--print`. `--plant emulated` or `--plant rod` makes only one of them.

use std::path::PathBuf;

use grasp_bench::objects::{ObjectKind, object_task};
use grasp_bench::rod_table::{object_markdown, run_object_task};
use grasp_bench::table::{markdown, run_task};
use grasp_bench::task::{TaskKind, arms, task};

const BEGIN: &str = "<!-- table:begin -->";
const END: &str = "<!-- table:end -->";
const ROD_BEGIN: &str = "<!-- rod-table:begin -->";
const ROD_END: &str = "<!-- rod-table:end -->";

/// The arms of the rod table: the Cosserat rod costs far more per tick than the emulator,
/// so the 16-section arm is left out.
fn rod_arms() -> Vec<(String, String)> {
    arms().into_iter().take(2).collect()
}

/// The rod plant's object-motion rows.
fn rod_table(only: Option<&Vec<String>>) -> Result<String, Box<dyn std::error::Error>> {
    let mut rows = Vec::new();
    for (label, toml) in rod_arms() {
        for kind in ObjectKind::ALL {
            if let Some(o) = only
                && (!label.starts_with(o[0].as_str()) || !kind.name().starts_with(o[1].as_str()))
            {
                continue;
            }
            let t = object_task(&label, &toml, kind)?;
            let r = run_object_task(&t, only.map(|o| o[2].as_str()))?;
            for row in &r {
                eprintln!(
                    "rod / {} / {} / {}: {:?}",
                    row.arm,
                    row.task.name(),
                    row.policy,
                    row.metrics
                );
            }
            rows.extend(r);
        }
    }
    Ok(object_markdown(&rows))
}

/// `doc` with the text between `begin` and `end` replaced by `table`.
fn splice(doc: &str, begin: &str, end: &str, table: &str) -> Result<String, String> {
    let (Some(b), Some(e)) = (doc.find(begin), doc.find(end)) else {
        return Err(format!("markers {begin} / {end} not found"));
    };
    Ok(format!("{}{begin}\n{table}{}", &doc[..b], &doc[e..]))
}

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
    let plant = args
        .iter()
        .position(|a| a == "--plant")
        .and_then(|i| args.get(i + 1))
        .map_or("both", String::as_str);
    let rod = (plant != "emulated")
        .then(|| rod_table(only.as_ref()))
        .transpose()?;
    if plant == "rod" {
        let path = PathBuf::from(env!("CARGO_MANIFEST_DIR")).join("../../docs/operator-effort.md");
        let table = rod.unwrap_or_default();
        if print {
            print!("{table}");
            return Ok(());
        }
        let doc = std::fs::read_to_string(&path)?;
        std::fs::write(&path, splice(&doc, ROD_BEGIN, ROD_END, &table)?)?;
        eprintln!("wrote {}", path.display());
        return Ok(());
    }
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
        if let Some(r) = &rod {
            print!("\n{r}");
        }
        return Ok(());
    }
    let path = PathBuf::from(env!("CARGO_MANIFEST_DIR")).join("../../docs/operator-effort.md");
    let doc = std::fs::read_to_string(&path)
        .map_err(|e| format!("cannot read {}: {e}", path.display()))?;
    let mut new =
        splice(&doc, BEGIN, END, &table).map_err(|e| format!("{}: {e}", path.display()))?;
    if let Some(r) = &rod {
        new =
            splice(&new, ROD_BEGIN, ROD_END, r).map_err(|e| format!("{}: {e}", path.display()))?;
    }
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
