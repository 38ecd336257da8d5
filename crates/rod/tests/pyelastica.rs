//! The rod against PyElastica 1.0 (PyPI `pyelastica`, in a venv under the test target
//! folder), the same parameters on both sides in one run, and against the closed forms:
//!
//! - end moment on PyElastica's soft arm → circular arc;
//! - cantilever under a transverse gravity and under an end force, with PyElastica's
//!   Timoshenko example parameters, against the Timoshenko beam (shear + bending);
//! - the soft arm wrapped onto a fixed cylinder by an end moment: contact extent, force;
//! - speed: the soft arm under gravity, the same dt and simulated time on both sides.
//!
//! The table is printed and written to `$CARGO_TARGET_TMPDIR/pyelastica-table.md`
//! (docs/physics.md quotes it). Shapes are asserted (within 1 % of the rod length of
//! PyElastica's); the speed ratio is reported, never asserted (real time).
//! Skips, saying why, only when PyPI cannot be reached.

#[path = "../../rcs/tests/tools/pyvenv.rs"]
mod pyvenv;

use std::fmt::Write as _;
use std::io::Write as _;
use std::process::{Command, Stdio};
use std::time::Instant;

use rod::{Clamp, Disc, Rod, RodParams, SHEAR_CORRECTION};
use serde_json::{Value, json};

#[derive(Clone, Copy)]
struct Cylinder {
    x_m: f64,
    z_m: f64,
    radius_m: f64,
    k: f64,
    nu: f64,
}

#[derive(Clone)]
struct Case {
    name: &'static str,
    n: usize,
    length_m: f64,
    params: RodParams,
    tip_moment_nm: f64,
    tip_force_x_n: f64,
    ramp_s: f64,
    dt_s: f64,
    time_s: f64,
    cylinder: Option<Cylinder>,
}

impl Case {
    fn json(&self) -> Value {
        let p = &self.params;
        json!({
            "name": self.name, "n": self.n, "length_m": self.length_m,
            "radius_m": p.radius_m, "density": p.density_kg_per_m3,
            "youngs_modulus_pa": p.youngs_modulus_pa, "shear_modulus_pa": p.shear_modulus_pa,
            "gravity": p.gravity_m_per_s2, "tip_moment_nm": self.tip_moment_nm,
            "tip_force_x_n": self.tip_force_x_n, "tip_force_z_n": 0.0, "ramp_s": self.ramp_s,
            "damping_per_s": p.damping_per_s, "dt_s": self.dt_s, "time_s": self.time_s,
            "cylinder": self.cylinder.map(|c| json!({
                "x_m": c.x_m, "z_m": c.z_m, "radius_m": c.radius_m, "k": c.k, "nu": c.nu,
            })),
        })
    }
}

struct Outcome {
    x: Vec<f64>,
    z: Vec<f64>,
    tip_angle_rad: f64,
    contact_n: Vec<f64>,
    /// |internal force of element 0| (N): at rest, the resultant of the contact forces.
    base_force_n: f64,
    wall_s: f64,
}

fn soft_arm() -> RodParams {
    RodParams {
        clamp: Clamp::FirstElement,
        ..RodParams::soft_arm()
    }
}

fn timoshenko() -> RodParams {
    RodParams {
        youngs_modulus_pa: 1e6,
        shear_modulus_pa: 1e4,
        density_kg_per_m3: 5000.0,
        radius_m: 0.25,
        damping_per_s: 1.4,
        ..soft_arm()
    }
}

/// Runs a case on our rod: loads updated every 10 steps (at the chunk's middle time).
fn ours(c: &Case) -> Outcome {
    let mut p = c.params;
    if let Some(cy) = c.cylinder {
        p.contact_stiffness_n_per_m = cy.k;
        p.contact_damping_n_s_per_m = cy.nu;
    }
    let mut rod = Rod::uniform(p, c.n, c.length_m).expect("rod");
    if let Some(cy) = c.cylinder {
        rod.add_disc(Disc::fixed(cy.x_m, cy.z_m, cy.radius_m).expect("disc"))
            .expect("add");
    }
    assert!(
        c.dt_s <= rod.stability_limit_s(),
        "{}: dt beyond the limit",
        c.name
    );
    let steps = (c.time_s / c.dt_s).round() as usize;
    let t0 = Instant::now();
    if c.tip_moment_nm == 0.0 && c.tip_force_x_n == 0.0 {
        rod.advance_steps(c.dt_s, steps);
    } else {
        let chunk = 10;
        let mut done = 0;
        while done < steps {
            let k = chunk.min(steps - done);
            let t = (done as f64 + 0.5 * k as f64) * c.dt_s;
            let f = if c.ramp_s > 0.0 {
                (t / c.ramp_s).min(1.0)
            } else {
                1.0
            };
            rod.set_tip_moment(f * c.tip_moment_nm).expect("moment");
            rod.set_node_force(c.n, f * c.tip_force_x_n, 0.0)
                .expect("force");
            rod.advance_steps(c.dt_s, k);
            done += k;
        }
    }
    let wall_s = t0.elapsed().as_secs_f64();
    let (x, z): (Vec<f64>, Vec<f64>) = rod.nodes().unzip();
    Outcome {
        x,
        z,
        tip_angle_rad: rod.angles_rad()[c.n - 1],
        contact_n: rod.contact_forces_n().to_vec(),
        base_force_n: rod
            .internal_force_n(0)
            .map_or(f64::NAN, |(x, z)| x.hypot(z)),
        wall_s,
    }
}

fn floats(v: &Value, key: &str) -> Vec<f64> {
    v[key]
        .as_array()
        .unwrap_or_else(|| panic!("{key} missing"))
        .iter()
        .map(|x| x.as_f64().expect("number"))
        .collect()
}

fn pyelastica(py: &std::path::Path, cases: &[Case]) -> Vec<Outcome> {
    let script = concat!(env!("CARGO_MANIFEST_DIR"), "/tests/pyelastica_cases.py");
    let mut child = Command::new(py)
        .arg(script)
        .stdin(Stdio::piped())
        .stdout(Stdio::piped())
        .spawn()
        .expect("python");
    let input = Value::Array(cases.iter().map(Case::json).collect()).to_string();
    child
        .stdin
        .take()
        .expect("stdin")
        .write_all(input.as_bytes())
        .expect("write");
    let out = child.wait_with_output().expect("python");
    assert!(out.status.success(), "pyelastica_cases.py failed");
    String::from_utf8_lossy(&out.stdout)
        .lines()
        .filter_map(|l| l.strip_prefix("RESULT "))
        .map(|l| {
            let v: Value = serde_json::from_str(l).expect("json");
            Outcome {
                x: floats(&v, "x"),
                z: floats(&v, "z"),
                tip_angle_rad: v["tip_angle_rad"].as_f64().expect("angle"),
                contact_n: floats(&v, "contact_n"),
                base_force_n: v["base_force_n"].as_f64().expect("base force"),
                wall_s: v["wall_s"].as_f64().expect("wall"),
            }
        })
        .collect()
}

fn check(fails: &mut Vec<String>, ok: bool, what: impl core::fmt::Display) {
    if !ok {
        fails.push(what.to_string());
    }
}

fn row(t: &mut String, case: &str, q: &str, a: f64, b: f64, r: String) {
    let _ = writeln!(
        t,
        "| {case} | {q} | {a:.5} | {b:.5} | {r} | {:+.5} |",
        a - b
    );
}

/// Largest node distance between two shapes (m).
fn shape_gap(a: &Outcome, b: &Outcome) -> f64 {
    a.x.iter()
        .zip(&a.z)
        .zip(b.x.iter().zip(&b.z))
        .map(|((xa, za), (xb, zb))| (xa - xb).hypot(za - zb))
        .fold(0.0, f64::max)
}

/// Arc length of the first and last element in contact (element midpoints, rest
/// lengths) and the total normal force.
fn contact_summary(o: &Outcome, l0: f64) -> (f64, f64, f64) {
    let on: Vec<usize> = (0..o.contact_n.len())
        .filter(|&j| o.contact_n[j] > 1e-9)
        .collect();
    let first = on.first().map_or(f64::NAN, |&j| (j as f64 + 0.5) * l0);
    let last = on.last().map_or(f64::NAN, |&j| (j as f64 + 0.5) * l0);
    (first, last, o.contact_n.iter().sum())
}

fn cases() -> Vec<Case> {
    let arm = soft_arm();
    let ei = arm.bend_stiffness_nm2();
    let tim = timoshenko();
    let q = 5.0; // N/m: 15 N over the 3 m beam, as the example's end load
    let g_q = q / (tim.density_kg_per_m3 * tim.area_m2());
    vec![
        Case {
            name: "end moment (soft arm, θ = 90°)",
            n: 40,
            length_m: 1.0,
            params: arm,
            tip_moment_nm: core::f64::consts::FRAC_PI_2 * ei,
            tip_force_x_n: 0.0,
            ramp_s: 1.0,
            dt_s: 1e-4,
            time_s: 6.0,
            cylinder: None,
        },
        Case {
            name: "cantilever, gravity (Timoshenko parameters, q = 5 N/m)",
            n: 100,
            length_m: 3.0,
            params: RodParams {
                gravity_m_per_s2: [-g_q, 0.0, 0.0],
                ..tim
            },
            tip_moment_nm: 0.0,
            tip_force_x_n: 0.0,
            ramp_s: 0.0,
            dt_s: 1e-3,
            time_s: 30.0,
            cylinder: None,
        },
        Case {
            name: "cantilever, end force 15 N (Timoshenko example)",
            n: 100,
            length_m: 3.0,
            params: tim,
            tip_moment_nm: 0.0,
            tip_force_x_n: -15.0,
            ramp_s: 5.0,
            dt_s: 1e-3,
            time_s: 30.0,
            cylinder: None,
        },
        Case {
            name: "wrap onto a fixed cylinder (soft arm, M = 3 EI)",
            n: 40,
            length_m: 1.0,
            params: RodParams {
                damping_per_s: 5.0,
                ..arm
            },
            tip_moment_nm: 3.0 * ei,
            tip_force_x_n: 0.0,
            ramp_s: 1.0,
            dt_s: 1e-4,
            time_s: 5.0,
            cylinder: Some(Cylinder {
                x_m: 0.2,
                z_m: 0.55,
                radius_m: 0.15,
                k: 1e6,
                nu: 10.0,
            }),
        },
        Case {
            name: "speed: soft arm under gravity, 2 s",
            n: 40,
            length_m: 1.0,
            params: RodParams {
                gravity_m_per_s2: [-9.80665, 0.0, 0.0],
                ..arm
            },
            tip_moment_nm: 0.0,
            tip_force_x_n: 0.0,
            ramp_s: 0.0,
            dt_s: 1e-4,
            time_s: 2.0,
            cylinder: None,
        },
    ]
}

#[test]
fn rod_agrees_with_pyelastica_and_the_closed_forms() {
    let Some(py) = pyvenv::venv_python(
        "pyvenv-elastica",
        "elastica",
        &["pyelastica==1.0.0"],
        "the rod against PyElastica",
    ) else {
        return;
    };
    let t_all = Instant::now();
    let mut fails: Vec<String> = Vec::new();
    let cases = cases();
    let theirs = pyelastica(&py, &cases);
    assert_eq!(theirs.len(), cases.len(), "one result per case");
    let mine: Vec<Outcome> = cases.iter().map(ours).collect();
    let mut t = String::new();
    let _ = writeln!(
        t,
        "| case | quantity | ours | PyElastica | reference | ours − PyElastica |"
    );
    let _ = writeln!(t, "|---|---|---|---|---|---|");
    let gap_limit = |c: &Case| 0.01 * c.length_m;

    // End moment: closed-form arc; the staggered grid turns (n-1)/n of θ.
    let (c, a, b) = (&cases[0], &mine[0], &theirs[0]);
    let ei = c.params.bend_stiffness_nm2();
    let theta = c.tip_moment_nm * c.length_m / ei;
    let r = ei / c.tip_moment_nm;
    let (cx, cz) = (r * (1.0 - theta.cos()), r * theta.sin());
    let grid = theta * (c.n - 1) as f64 / c.n as f64;
    row(
        &mut t,
        c.name,
        "tip angle (°)",
        a.tip_angle_rad.to_degrees(),
        b.tip_angle_rad.to_degrees(),
        format!("{:.3} ((n−1)/n · 90)", grid.to_degrees()),
    );
    row(
        &mut t,
        c.name,
        "tip x (m)",
        a.x[c.n],
        b.x[c.n],
        format!("{cx:.5} (arc)"),
    );
    row(
        &mut t,
        c.name,
        "tip z (m)",
        a.z[c.n],
        b.z[c.n],
        format!("{cz:.5} (arc)"),
    );
    let mut base_frame = Case { ..c.clone() };
    base_frame.params.clamp = Clamp::BaseFrame;
    let bf = ours(&base_frame);
    let bf_gap = (bf.x[c.n] - cx).hypot(bf.z[c.n] - cz);
    let _ = writeln!(
        t,
        "| {} | tip − arc, ours with the base-frame clamp (m) | {bf_gap:.5} | | 0 | |",
        c.name
    );
    let gap0 = shape_gap(a, b);
    check(
        &mut fails,
        gap0 < gap_limit(c),
        format!("{}: shapes {gap0} m apart", c.name),
    );
    check(
        &mut fails,
        (a.tip_angle_rad - grid).abs() < 2e-3,
        format!("{}: angle", c.name),
    );
    check(
        &mut fails,
        bf_gap < 2e-3,
        format!("base-frame clamp tip {bf_gap} m from the arc"),
    );

    // Timoshenko cantilevers: w = F L/S + F L³/(3B); w = q L²/(2S) + q L⁴/(8B).
    let tim = &cases[1].params;
    let s = SHEAR_CORRECTION * tim.shear_modulus_pa * tim.area_m2();
    let bb = tim.bend_stiffness_nm2();
    let l = 3.0;
    let q = -cases[1].params.gravity_m_per_s2[0] * tim.density_kg_per_m3 * tim.area_m2();
    let w_q = q * l * l / (2.0 * s) + q * l.powi(4) / (8.0 * bb);
    let w_f = 15.0 * l / s + 15.0 * l.powi(3) / (3.0 * bb);
    for (i, w) in [(1, w_q), (2, w_f)] {
        let (c, a, b) = (&cases[i], &mine[i], &theirs[i]);
        row(
            &mut t,
            c.name,
            "tip deflection (m)",
            -a.x[c.n],
            -b.x[c.n],
            format!("{w:.5} (Timoshenko)"),
        );
        let gap = shape_gap(a, b);
        check(
            &mut fails,
            gap < gap_limit(c),
            format!("{}: shapes {gap} m apart", c.name),
        );
        check(
            &mut fails,
            (-a.x[c.n] - w).abs() < 0.02 * w,
            format!("{}: {} vs {w}", c.name, -a.x[c.n]),
        );
    }

    // Wrap: contact extent and total normal force.
    let (c, a, b) = (&cases[3], &mine[3], &theirs[3]);
    let l0 = c.length_m / c.n as f64;
    let (fa, la, na) = contact_summary(a, l0);
    let (fb, lb, _) = contact_summary(b, l0);
    row(&mut t, c.name, "contact from s (m)", fa, fb, String::new());
    row(&mut t, c.name, "contact to s (m)", la, lb, String::new());
    let _ = writeln!(
        t,
        "| {} | Σ k·γ over our elements (N) | {na:.5} | | | |",
        c.name
    );
    row(
        &mut t,
        c.name,
        "contact resultant = base reaction (N)",
        a.base_force_n,
        b.base_force_n,
        String::new(),
    );
    row(
        &mut t,
        c.name,
        "tip x (m)",
        a.x[c.n],
        b.x[c.n],
        String::new(),
    );
    row(
        &mut t,
        c.name,
        "tip z (m)",
        a.z[c.n],
        b.z[c.n],
        String::new(),
    );
    let gap3 = shape_gap(a, b);
    check(
        &mut fails,
        gap3 < gap_limit(c),
        format!("{}: shapes {gap3} m apart", c.name),
    );
    check(
        &mut fails,
        (fa - fb).abs() <= 2.0 * l0 && (la - lb).abs() <= 2.0 * l0,
        "contact extent",
    );
    let (ra, rb) = (a.base_force_n, b.base_force_n);
    check(
        &mut fails,
        (ra - rb).abs() < 0.05 * rb.max(1.0),
        format!("contact resultant {ra} vs {rb}"),
    );

    // Speed (reported only).
    let (c, a, b) = (&cases[4], &mine[4], &theirs[4]);
    let steps = (c.time_s / c.dt_s).round();
    row(
        &mut t,
        c.name,
        "tip sag (m)",
        -a.x[c.n],
        -b.x[c.n],
        "0.1829 (notes, PyElastica 12 s)".into(),
    );
    let _ = writeln!(
        t,
        "| {} | wall time per step (µs) | {:.3} | {:.2} | speed ratio {:.0}× | |",
        c.name,
        a.wall_s / steps * 1e6,
        b.wall_s / steps * 1e6,
        b.wall_s / a.wall_s
    );
    let gap4 = shape_gap(a, b);
    check(
        &mut fails,
        gap4 < gap_limit(c),
        format!("{}: shapes {gap4} m apart", c.name),
    );
    for (i, c) in cases.iter().enumerate() {
        let _ = writeln!(
            t,
            "| {} | largest node distance ours − PyElastica (% of L) | {:.4} | | < 1 | |",
            c.name,
            100.0 * shape_gap(&mine[i], &theirs[i]) / c.length_m
        );
    }
    let _ = writeln!(
        t,
        "\nWhole check: {:.1} s wall.",
        t_all.elapsed().as_secs_f64()
    );
    println!("{t}");
    let out = std::path::Path::new(env!("CARGO_TARGET_TMPDIR")).join("pyelastica-table.md");
    std::fs::write(&out, &t).expect("write table");
    eprintln!("table written to {}", out.display());
    assert!(fails.is_empty(), "{}", fails.join("\n"));
}
