//! The rules of `ARCHITECTURE.md`, checked: which crate may depend on which (from
//! `cargo metadata`), that the cores stay free of clock, socket and file crates, and that no
//! two source files of a crate import each other, directly or round a circle.
//!
//! A new crate makes [`every_member_is_placed`] fail until it is given a layer in [`LAYERS`]
//! (and a paragraph in `ARCHITECTURE.md`'s code map).

use std::collections::{BTreeMap, BTreeSet};
use std::path::{Path, PathBuf};

use serde_json::Value;

/// The floors of the house, lowest first. A crate's normal and build dependencies on other
/// workspace crates must be on a lower floor, or on its own floor when listed in
/// [`SAME_FLOOR`]. Dev-dependencies may also reach a program on the same floor (the OCU's
/// end-to-end tests run an RCS), never a higher floor.
#[derive(Debug, Clone, Copy, PartialEq, Eq, PartialOrd, Ord)]
enum Layer {
    /// `no_std` cores: time and inputs are arguments; no clock, socket, file or thread.
    Core,
    /// std libraries under the programs: log files, config errors, the valve bus.
    Support,
    /// The two programs (and their library halves).
    Program,
    /// Tools and the facade over the programs.
    Tool,
}

/// Every workspace member and its floor. Crates being added by work in flight are listed in
/// [`PLANNED`] and accepted once they exist.
const LAYERS: &[(&str, Layer)] = &[
    ("octarm-kin", Layer::Core),
    ("synergy", Layer::Core),
    ("link", Layer::Core),
    ("canopen", Layer::Core),
    ("rod", Layer::Core),
    ("valve-node", Layer::Core),
    ("config-error", Layer::Support),
    ("runlog", Layer::Support),
    ("logschema", Layer::Support),
    ("valvebus", Layer::Support),
    ("rcs", Layer::Program),
    ("ocu", Layer::Program),
    ("figures", Layer::Tool),
    ("grasp-bench", Layer::Tool),
    ("octarm", Layer::Tool),
];

/// Crates other work is adding (none at present). Their rules apply as soon as they are
/// members.
const PLANNED: &[(&str, Layer)] = &[];

/// Same-floor dependencies that are allowed (anything else on one floor is refused, so the
/// floors stay meaningful).
const SAME_FLOOR: &[(&str, &str)] = &[
    ("synergy", "octarm-kin"),
    ("logschema", "runlog"),
    ("valve-node", "canopen"),
    ("rod", "octarm-kin"),
];

/// Crates that read clocks, open sockets or files, start threads or talk to the OS. None may
/// be an always-on (non-optional) dependency of a core, directly or through other crates.
const OS_CRATES: &[&str] = &[
    "libc",
    "rustix",
    "nix",
    "windows-sys",
    "socket2",
    "mio",
    "tokio",
    "async-std",
    "smol",
    "socketcan",
    "signal-hook",
    "crossbeam-channel",
    "getrandom",
    "chrono",
    "time",
    "tempfile",
    "memmap2",
    "walkdir",
    "tracing-subscriber",
    "gilrs",
    "crossterm",
    "foxglove",
    "mcap",
];

fn root() -> PathBuf {
    PathBuf::from(env!("CARGO_MANIFEST_DIR"))
}

/// `cargo metadata` of the workspace, run once for all the tests here.
fn metadata() -> &'static Value {
    static META: std::sync::OnceLock<Value> = std::sync::OnceLock::new();
    META.get_or_init(run_metadata)
}

fn run_metadata() -> Value {
    let out = std::process::Command::new(env!("CARGO"))
        .args([
            "metadata",
            "--format-version",
            "1",
            "--offline",
            "--manifest-path",
        ])
        .arg(root().join("Cargo.toml"))
        .output()
        .expect("run cargo metadata");
    assert!(
        out.status.success(),
        "cargo metadata failed: {}",
        String::from_utf8_lossy(&out.stderr)
    );
    serde_json::from_slice(&out.stdout).expect("cargo metadata JSON")
}

fn layer(name: &str) -> Option<Layer> {
    LAYERS
        .iter()
        .chain(PLANNED)
        .find(|(n, _)| *n == name)
        .map(|(_, l)| *l)
}

/// One declared dependency.
#[derive(Debug, Clone)]
struct Dep {
    name: String,
    kind: Option<String>,
    optional: bool,
    /// The `cfg(...)` of a platform-specific dependency.
    target: Option<String>,
}

/// Package name → declared dependencies (all versions of a name merged), and the workspace
/// members with their manifest folders.
fn packages(m: &Value) -> (BTreeMap<String, Vec<Dep>>, BTreeMap<String, PathBuf>) {
    let members: BTreeSet<&str> = m["workspace_members"]
        .as_array()
        .expect("workspace_members")
        .iter()
        .filter_map(Value::as_str)
        .collect();
    let mut deps: BTreeMap<String, Vec<Dep>> = BTreeMap::new();
    let mut ws = BTreeMap::new();
    for p in m["packages"].as_array().expect("packages") {
        let name = p["name"].as_str().expect("name").to_string();
        if members.contains(p["id"].as_str().expect("id")) {
            let manifest = PathBuf::from(p["manifest_path"].as_str().expect("manifest"));
            ws.insert(
                name.clone(),
                manifest.parent().expect("folder").to_path_buf(),
            );
        }
        let list = deps.entry(name).or_default();
        for d in p["dependencies"].as_array().expect("dependencies") {
            list.push(Dep {
                name: d["name"].as_str().expect("dep name").to_string(),
                kind: d["kind"].as_str().map(str::to_string),
                optional: d["optional"].as_bool().unwrap_or(false),
                target: d["target"].as_str().map(str::to_string),
            });
        }
    }
    (deps, ws)
}

#[test]
fn every_member_is_placed() {
    let (_, ws) = packages(metadata());
    let unplaced: Vec<&String> = ws.keys().filter(|n| layer(n).is_none()).collect();
    assert!(
        unplaced.is_empty(),
        "crates without a floor: {unplaced:?}. Give each a Layer in tests/architecture.rs \
         (LAYERS) and a paragraph in ARCHITECTURE.md's code map"
    );
    for (n, _) in LAYERS {
        assert!(
            ws.contains_key(*n),
            "{n} is in LAYERS but not a workspace member"
        );
    }
}

#[test]
fn dependencies_point_down() {
    let (deps, ws) = packages(metadata());
    let mut wrong = Vec::new();
    for name in ws.keys() {
        let Some(from) = layer(name) else { continue };
        for d in &deps[name] {
            let Some(to) = ws.contains_key(&d.name).then(|| layer(&d.name)).flatten() else {
                continue;
            };
            let dev = d.kind.as_deref() == Some("dev");
            let ok = to < from
                || (to == from && SAME_FLOOR.contains(&(name.as_str(), d.name.as_str())))
                || (dev && to == from && from >= Layer::Program);
            if !ok {
                wrong.push(format!(
                    "{name} ({from:?}) -> {} ({to:?}){}",
                    d.name,
                    if dev { " [dev]" } else { "" }
                ));
            }
        }
    }
    assert!(
        wrong.is_empty(),
        "dependencies that do not point down (see ARCHITECTURE.md, 'Who may use whom'):\n{}",
        wrong.join("\n")
    );
}

/// The valve bus's layering (ARCHITECTURE.md): the node logic is firmware-ready (no
/// allocation, no `unsafe`, only `canopen`, `embedded-can` and `nb` as dependencies); the
/// manager sits on it; the RCS holds neither (it talks to the bus only through
/// `valvebus`, whose manager it wraps as a `Plant`).
#[test]
fn the_valve_bus_layers_hold() {
    let (deps, ws) = packages(metadata());
    let normal = |n: &str| -> BTreeSet<String> {
        deps[n]
            .iter()
            .filter(|d| d.kind.is_none())
            .map(|d| d.name.clone())
            .collect()
    };
    let node = normal("valve-node");
    let allowed: BTreeSet<String> = ["canopen", "embedded-can", "nb"].map(str::to_string).into();
    assert!(
        node.is_subset(&allowed),
        "valve-node depends on {:?}; allowed: {allowed:?}",
        node
    );
    let bus = normal("valvebus");
    assert!(
        bus.contains("valve-node") && bus.contains("canopen"),
        "{bus:?}"
    );
    assert!(
        normal("rcs").contains("valvebus"),
        "rcs uses the bus through valvebus"
    );
    let src = ws["valve-node"].join("src");
    for e in std::fs::read_dir(&src).expect("valve-node/src").flatten() {
        let text = code(&std::fs::read_to_string(e.path()).expect("read"));
        for banned in ["alloc::", "extern crate", "std::", "Vec<", "Box<", "String"] {
            assert!(
                !text.contains(banned),
                "{}: `{banned}` in the allocation-free node logic",
                e.path().display()
            );
        }
    }
    let lib = std::fs::read_to_string(src.join("lib.rs")).expect("lib.rs");
    assert!(
        lib.contains("#![forbid(unsafe_code)]"),
        "valve-node forbids unsafe"
    );
    // No CANopen state machine in the RCS: it parses no SDO, PDO or NMT traffic itself.
    let mut found = Vec::new();
    for (m, file) in modules(&ws["rcs"].join("src")) {
        let text = code(&std::fs::read_to_string(&file).expect("read"));
        for pat in [
            "Message::SdoRequest",
            "Message::SdoResponse",
            "Message::Tpdo",
            "Message::Rpdo",
            "Message::Nmt",
            "Message::Sync",
        ] {
            if text.contains(pat) {
                found.push(format!("rcs::{m}: {pat}"));
            }
        }
    }
    assert!(
        found.is_empty(),
        "CANopen protocol code in rcs (belongs in valvebus or valve-node): {found:?}"
    );
}

#[test]
fn no_circle_between_crates() {
    // Cargo refuses circles of normal dependencies; dev-dependencies can still close one
    // (a core's test using a program that uses the core). Count every kind.
    let (deps, ws) = packages(metadata());
    let graph: BTreeMap<String, Vec<String>> = ws
        .keys()
        .map(|n| {
            let to = deps[n]
                .iter()
                .filter(|d| ws.contains_key(&d.name) && d.name != *n)
                .map(|d| d.name.clone())
                .collect();
            (n.clone(), to)
        })
        .collect();
    let circles = circles(&graph);
    assert!(circles.is_empty(), "crate circles: {circles:?}");
}

#[test]
fn cores_have_no_clock_socket_or_file_crates() {
    let (deps, ws) = packages(metadata());
    for (name, folder) in &ws {
        if layer(name) != Some(Layer::Core) {
            continue;
        }
        // Always-on normal dependencies, followed through every crate of the graph.
        let mut seen = BTreeSet::new();
        let mut todo = vec![(name.clone(), vec![name.clone()])];
        while let Some((n, chain)) = todo.pop() {
            if !seen.insert(n.clone()) {
                continue;
            }
            assert!(
                !OS_CRATES.contains(&n.as_str()),
                "core {name} depends on {n}, an OS crate: {}",
                chain.join(" -> ")
            );
            for d in deps.get(&n).into_iter().flatten() {
                // A dependency for an operating system (`cfg(target_os = "linux")`, a
                // `…-linux-android` triple, as `cpufeatures` has for `libc`) does not exist
                // on the bare-metal targets the cores are built for.
                let os_only = d.target.as_deref().is_some_and(|t| {
                    !t.contains("\"none\"")
                        && [
                            "target_os",
                            "target_vendor",
                            "target_family",
                            "unix",
                            "windows",
                            "linux",
                            "android",
                            "apple",
                        ]
                        .iter()
                        .any(|w| t.contains(w))
                });
                if d.kind.is_none() && !d.optional && !os_only {
                    let mut c = chain.clone();
                    c.push(d.name.clone());
                    todo.push((d.name.clone(), c));
                }
            }
        }
        let lib = std::fs::read_to_string(folder.join("src/lib.rs")).expect("lib.rs");
        assert!(
            lib.contains("#![no_std]") || lib.contains("no_std)]"),
            "core {name} is not no_std (src/lib.rs has no #![no_std] / cfg_attr no_std)"
        );
    }
}

/// Every circle of the graph (its strongly connected components of more than one node),
/// each sorted.
fn circles(graph: &BTreeMap<String, Vec<String>>) -> Vec<Vec<String>> {
    // Tarjan's algorithm, recursive (graphs here have tens of nodes).
    struct T<'g> {
        g: &'g BTreeMap<String, Vec<String>>,
        index: BTreeMap<&'g str, usize>,
        low: BTreeMap<&'g str, usize>,
        stack: Vec<&'g str>,
        on: BTreeSet<&'g str>,
        out: Vec<Vec<String>>,
    }
    impl<'g> T<'g> {
        fn visit(&mut self, v: &'g str) {
            let i = self.index.len();
            self.index.insert(v, i);
            self.low.insert(v, i);
            self.stack.push(v);
            self.on.insert(v);
            for w in self.g.get(v).into_iter().flatten() {
                let w = w.as_str();
                if !self.g.contains_key(w) {
                    continue;
                }
                if !self.index.contains_key(w) {
                    self.visit(w);
                    let l = self.low[v].min(self.low[w]);
                    self.low.insert(v, l);
                } else if self.on.contains(w) {
                    let l = self.low[v].min(self.index[w]);
                    self.low.insert(v, l);
                }
            }
            if self.low[v] == self.index[v] {
                let mut c = Vec::new();
                while let Some(w) = self.stack.pop() {
                    self.on.remove(w);
                    c.push(w.to_string());
                    if w == v {
                        break;
                    }
                }
                if c.len() > 1 {
                    c.sort();
                    self.out.push(c);
                }
            }
        }
    }
    let mut t = T {
        g: graph,
        index: BTreeMap::new(),
        low: BTreeMap::new(),
        stack: Vec::new(),
        on: BTreeSet::new(),
        out: Vec::new(),
    };
    for v in graph.keys() {
        if !t.index.contains_key(v.as_str()) {
            t.visit(v);
        }
    }
    t.out
}

// ---- import circles between the files of a crate ----

/// The library modules of a crate: module path (`plant::can`) → file. `src/main.rs` and
/// `src/bin/` are left out (each is its own crate root and imports the library by name).
fn modules(src: &Path) -> BTreeMap<String, PathBuf> {
    fn walk(dir: &Path, prefix: &[String], out: &mut BTreeMap<String, PathBuf>) {
        let Ok(entries) = std::fs::read_dir(dir) else {
            return;
        };
        for e in entries.flatten() {
            let p = e.path();
            let stem = p
                .file_stem()
                .and_then(|s| s.to_str())
                .unwrap_or("")
                .to_string();
            if p.is_dir() {
                if prefix.is_empty() && stem == "bin" {
                    continue;
                }
                let mut next = prefix.to_vec();
                next.push(stem);
                walk(&p, &next, out);
            } else if p.extension().is_some_and(|x| x == "rs") {
                let mut path = prefix.to_vec();
                match (prefix.is_empty(), stem.as_str()) {
                    (true, "lib") => {}
                    (true, "main") => continue,
                    (_, "mod") => {}
                    _ => path.push(stem),
                }
                out.insert(path.join("::"), p);
            }
        }
    }
    let mut out = BTreeMap::new();
    walk(src, &[], &mut out);
    out
}

/// The code of a file without comments, string literals and its trailing `#[cfg(test)]`
/// module (whose `super::` means the file itself).
fn code(text: &str) -> String {
    let text = match text.find("#[cfg(test)]\nmod ") {
        Some(i) => &text[..i],
        None => text,
    };
    let mut out = String::with_capacity(text.len());
    let b = text.as_bytes();
    let mut i = 0;
    while i < b.len() {
        if b[i] == b'/' && b.get(i + 1) == Some(&b'/') {
            while i < b.len() && b[i] != b'\n' {
                i += 1;
            }
        } else if b[i] == b'/' && b.get(i + 1) == Some(&b'*') {
            i += 2;
            while i + 1 < b.len() && !(b[i] == b'*' && b[i + 1] == b'/') {
                i += 1;
            }
            i += 2;
        } else if b[i] == b'"' {
            i += 1;
            while i < b.len() && b[i] != b'"' {
                i += if b[i] == b'\\' { 2 } else { 1 };
            }
            i += 1;
            out.push_str("\"\"");
        } else if b[i] == b'\'' && b.get(i + 2) == Some(&b'\'') {
            out.push_str("' '");
            i += 3;
        } else {
            let ch = text[i..].chars().next().unwrap_or(' ');
            out.push(ch);
            i += ch.len_utf8();
        }
    }
    out
}

fn ident_char(c: char) -> bool {
    c.is_alphanumeric() || c == '_'
}

/// The paths of a use tree or path expression starting at `s` (just after `crate::`,
/// `super::` or a module name and its `::`): `a::b::{c, d::e}` → `[a,b,c]`, `[a,b,d,e]`.
fn paths(s: &str) -> Vec<Vec<String>> {
    fn tree(s: &str, pos: &mut usize, prefix: Vec<String>, out: &mut Vec<Vec<String>>) {
        let b = s.as_bytes();
        let mut path = prefix;
        loop {
            while *pos < b.len() && (b[*pos] as char).is_whitespace() {
                *pos += 1;
            }
            if *pos < b.len() && b[*pos] == b'{' {
                *pos += 1;
                loop {
                    tree(s, pos, path.clone(), out);
                    while *pos < b.len() && (b[*pos] as char).is_whitespace() {
                        *pos += 1;
                    }
                    match b.get(*pos) {
                        Some(b',') => *pos += 1,
                        Some(b'}') => {
                            *pos += 1;
                            break;
                        }
                        _ => break,
                    }
                    while *pos < b.len() && (b[*pos] as char).is_whitespace() {
                        *pos += 1;
                    }
                    if b.get(*pos) == Some(&b'}') {
                        *pos += 1;
                        break;
                    }
                }
                return;
            }
            let start = *pos;
            while *pos < b.len() && ident_char(b[*pos] as char) {
                *pos += 1;
            }
            if *pos > start {
                path.push(s[start..*pos].to_string());
            }
            if s[*pos..].starts_with("::") {
                *pos += 2;
            } else {
                // An ` as x` rename or the end of the path.
                while *pos < b.len() && !matches!(b[*pos], b',' | b'}' | b';') {
                    if b[*pos] == b'{' || b[*pos] == b'(' {
                        break;
                    }
                    *pos += 1;
                }
                out.push(path);
                return;
            }
        }
    }
    let mut out = Vec::new();
    let mut pos = 0;
    tree(s, &mut pos, Vec::new(), &mut out);
    out
}

/// Module → modules its file imports from (`crate::`, `super::`, `self::` and declared
/// child-module paths), resolved to the longest existing module prefix. The crate root
/// (`lib.rs`, an index of modules and re-exports) is left out as a node, and so is a
/// child's use of its own parent module (a folder's `mod.rs` declares what its files share;
/// see ARCHITECTURE.md): every other arrow counts.
fn import_graph(mods: &BTreeMap<String, PathBuf>) -> BTreeMap<String, Vec<String>> {
    let mut graph = BTreeMap::new();
    for (m, file) in mods {
        if m.is_empty() {
            continue;
        }
        let text = code(&std::fs::read_to_string(file).expect("read source"));
        let here: Vec<String> = m.split("::").map(str::to_string).collect();
        // `super` of module `a::b` (file `a/b.rs` or `a/b/mod.rs`) is `a`.
        let parent: Vec<String> = here[..here.len() - 1].to_vec();
        let children: BTreeSet<String> = mods
            .keys()
            .filter_map(|k| k.strip_prefix(&format!("{m}::")))
            .filter(|k| !k.contains("::"))
            .map(str::to_string)
            .collect();
        let mut targets = BTreeSet::new();
        let chars: Vec<(usize, char)> = text.char_indices().collect();
        for (k, &(i, _)) in chars.iter().enumerate() {
            let before = if k == 0 { ' ' } else { chars[k - 1].1 };
            if ident_char(before) || before == ':' {
                continue;
            }
            let rest = &text[i..];
            let (base, after): (Vec<String>, &str) = if let Some(r) = rest.strip_prefix("crate::") {
                (Vec::new(), r)
            } else if let Some(r) = rest.strip_prefix("super::") {
                let mut b = parent.clone();
                let mut r = r;
                while let Some(x) = r.strip_prefix("super::") {
                    b.pop();
                    r = x;
                }
                (b, r)
            } else if let Some(r) = rest.strip_prefix("self::") {
                (here.clone(), r)
            } else {
                let name: String = rest.chars().take_while(|c| ident_char(*c)).collect();
                match rest[name.len()..].strip_prefix("::") {
                    Some(r) if children.contains(&name) => {
                        let mut b = here.clone();
                        b.push(name);
                        (b, r)
                    }
                    _ => continue,
                }
            };
            for p in paths(after) {
                let mut full = base.clone();
                full.extend(p);
                let target = (0..=full.len())
                    .rev()
                    .map(|n| full[..n].join("::"))
                    .find(|t| mods.contains_key(t));
                if let Some(t) = target
                    && !t.is_empty()
                    && t != *m
                    && t != parent.join("::")
                {
                    targets.insert(t);
                }
            }
        }
        graph.insert(m.clone(), targets.into_iter().collect());
    }
    graph
}

#[test]
fn no_import_circle_between_files() {
    let (_, ws) = packages(metadata());
    let mut found = Vec::new();
    for (name, folder) in &ws {
        let mods = modules(&folder.join("src"));
        let graph = import_graph(&mods);
        for c in circles(&graph) {
            found.push(format!("{name}: {}", c.join(" <-> ")));
        }
    }
    assert!(
        found.is_empty(),
        "files that import each other (round a circle):\n{}",
        found.join("\n")
    );
}

#[test]
fn the_import_scanner_sees_paths_and_groups() {
    assert_eq!(
        paths("a::b::{c, d::e as f, self}; x"),
        vec![
            vec!["a", "b", "c"],
            vec!["a", "b", "d", "e"],
            vec!["a", "b", "self"],
        ]
    );
    assert_eq!(
        paths("run::contact_record(core)"),
        vec![vec!["run", "contact_record"]]
    );
    let text = "// crate::gone\nuse crate::a::X;\nfn f() { crate::b::g(\"crate::c\") }\n#[cfg(test)]\nmod tests { use crate::d; }\n";
    let mut mods = BTreeMap::new();
    let dir = std::env::temp_dir().join(format!("octarm-arch-{}", std::process::id()));
    std::fs::create_dir_all(&dir).expect("temp");
    for (m, body) in [("x", text), ("a", ""), ("b", ""), ("c", ""), ("d", "")] {
        let f = dir.join(format!("{m}.rs"));
        std::fs::write(&f, body).expect("write");
        mods.insert(m.to_string(), f);
    }
    let g = import_graph(&mods);
    std::fs::remove_dir_all(&dir).ok();
    assert_eq!(g["x"], vec!["a".to_string(), "b".to_string()]);
    let circle: BTreeMap<String, Vec<String>> = [
        ("p".to_string(), vec!["q".to_string()]),
        ("q".to_string(), vec!["p".to_string()]),
        ("r".to_string(), vec!["p".to_string()]),
    ]
    .into();
    assert_eq!(
        circles(&circle),
        vec![vec!["p".to_string(), "q".to_string()]]
    );
}
