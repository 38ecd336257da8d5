//! Regenerates the operator-effort table in `docs/operator-effort.md` (between the
//! `<!-- table:begin -->` and `<!-- table:end -->` markers), or prints it with `--print`.

use std::path::PathBuf;

use grasp_bench::table::{markdown, run_task};
use grasp_bench::task::{TaskKind, arms, task};

const BEGIN: &str = "<!-- table:begin -->";
const END: &str = "<!-- table:end -->";

fn main() -> Result<(), Box<dyn std::error::Error>> {
    let print = std::env::args().any(|a| a == "--print");
    let mut rows = Vec::new();
    for (label, toml) in arms() {
        for kind in TaskKind::ALL {
            let t = task(&label, &toml, kind)?;
            let r = run_task(&t)?;
            for row in &r {
                eprintln!("{} / {} / {}: {:?}", row.arm, row.task.name(), row.policy, row.metrics);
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
