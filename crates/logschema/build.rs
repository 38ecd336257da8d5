//! Compiles `proto/` with protox (pure Rust: no `protoc` on the build machine) into prost
//! types, and writes the FileDescriptorSet that the log stores as each channel's schema.

use std::path::PathBuf;

use prost::Message as _;

const PROTO: &str = "proto/octarm/rcs/v1/rcs.proto";

fn main() -> Result<(), Box<dyn std::error::Error>> {
    println!("cargo:rerun-if-changed=proto");
    let fds = protox::compile([PROTO], ["proto"])?;
    let out = PathBuf::from(std::env::var("OUT_DIR")?);
    // Source info kept: the field comments travel with the schema into every log (once, as
    // the `/rcs/config` channel's schema; the other channels store the compact set).
    std::fs::write(out.join("rcs_descriptor.bin"), fds.encode_to_vec())?;
    let mut compact = fds.clone();
    for f in &mut compact.file {
        f.source_code_info = None;
    }
    std::fs::write(
        out.join("rcs_descriptor_compact.bin"),
        compact.encode_to_vec(),
    )?;
    prost_build::Config::new().out_dir(&out).compile_fds(fds)?;
    Ok(())
}
