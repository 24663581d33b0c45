//! What the command-line integration tests share: a temporary directory that
//! is removed when the test ends, and the `grasp` binary run with colour off.
//! Each test binary includes it (`mod common;`) and uses a part of it.
#![allow(dead_code)]

use std::path::{Path, PathBuf};
use std::process::{Command, Output};

/// A fresh directory for one test (`grasp-KIND-PID-TEST` under the system's
/// temporary directory), removed when dropped.
pub struct TempDir(pub PathBuf);

impl TempDir {
    /// Made empty: whatever an earlier run left there is removed first.
    pub fn new(kind: &str, test: &str) -> TempDir {
        let dir = std::env::temp_dir().join(format!("grasp-{kind}-{}-{test}", std::process::id()));
        let _ = std::fs::remove_dir_all(&dir);
        std::fs::create_dir_all(&dir).unwrap();
        TempDir(dir)
    }

    /// Write `name` in the directory; its path as text.
    pub fn write(&self, name: &str, bytes: impl AsRef<[u8]>) -> String {
        let p = self.0.join(name);
        std::fs::write(&p, bytes).unwrap();
        p.display().to_string()
    }

    /// Copy the file `from` into the directory under its own name; the
    /// copy's path as text.
    pub fn copy(&self, from: &Path) -> String {
        let p = self.0.join(from.file_name().unwrap());
        std::fs::copy(from, &p).unwrap();
        p.display().to_string()
    }

    /// The path of `name` in the directory, as text.
    pub fn path(&self, name: &str) -> String {
        self.0.join(name).display().to_string()
    }
}

impl std::ops::Deref for TempDir {
    type Target = Path;
    fn deref(&self) -> &Path {
        &self.0
    }
}

impl Drop for TempDir {
    fn drop(&mut self) {
        let _ = std::fs::remove_dir_all(&self.0);
    }
}

/// Every file under `dir`, recursively, that `keep` accepts, sorted by
/// path.
pub fn files_under(dir: &Path, keep: impl Fn(&Path) -> bool) -> Vec<PathBuf> {
    fn walk(dir: &Path, keep: &dyn Fn(&Path) -> bool, out: &mut Vec<PathBuf>) {
        for entry in std::fs::read_dir(dir).unwrap() {
            let p = entry.unwrap().path();
            if p.is_dir() {
                walk(&p, keep, out);
            } else if keep(&p) {
                out.push(p);
            }
        }
    }
    let mut out = Vec::new();
    walk(dir, &keep, &mut out);
    out.sort();
    out
}

/// Whether `p`'s extension is one of `exts`.
pub fn has_extension(p: &Path, exts: &[&str]) -> bool {
    p.extension()
        .and_then(|e| e.to_str())
        .is_some_and(|e| exts.contains(&e))
}

/// The `grasp` binary with `args`, colour off.
pub fn grasp_command(args: &[&str]) -> Command {
    let mut c = Command::new(env!("CARGO_BIN_EXE_grasp"));
    c.args(args).env("NO_COLOR", "1");
    c
}

/// Run the `grasp` binary with `args`, colour off, to completion.
pub fn grasp(args: &[&str]) -> Output {
    grasp_command(args).output().unwrap()
}

/// `grasp bench-suite generate --seed SEED --per-level PER_LEVEL OUT`,
/// which must succeed.
pub fn generate_suite(seed: u64, per_level: usize, out: &Path) {
    let o = grasp(&[
        "bench-suite",
        "generate",
        "--seed",
        &seed.to_string(),
        "--per-level",
        &per_level.to_string(),
        out.to_str().unwrap(),
    ]);
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
}

/// A LongVIL task: the wrong-reference repair example of `examples/repair/`
/// as it was before LongVIL's world moved its yellow prism (the editor and
/// SARIF tests snapshot its findings).
pub const WRONG_REFERENCE_TASK: &str = r#"{
 "id": "wrong_reference",
 "object_list": [
  "blue hexagonalprism",
  "green cuboid",
  "orange cylinder",
  "yellow triangularprism"
 ],
 "level": "2",
 "action_sequences": [
  "pick('green cuboid')",
  "place('blue hexagonalprism','front')",
  "pick('yellow triangularprism')",
  "place('blue hexagonalprism','left')",
  "pick('orange cylinder')",
  "place('blue hexagonalprism','top')"
 ],
 "class": "blockmanipulation",
 "positions": {
  "blue hexagonalprism": {
   "x": -0.15,
   "y": -0.6,
   "z": 0.03
  },
  "green cuboid": {
   "x": 0.05,
   "y": -0.5,
   "z": 0.03
  },
  "yellow triangularprism": {
   "x": -0.15,
   "y": -0.4,
   "z": 0.03
  },
  "orange cylinder": {
   "x": 0.1,
   "y": -0.3,
   "z": 0.03
  }
 },
 "code": [
  "green_cuboid_pos=getpos('green cuboid')",
  "moveto(green_cuboid_pos)",
  "pick()",
  "blue_hexagonalprism_front=getpos('yellow triangularprism','front')",
  "moveto(blue_hexagonalprism_front)",
  "place()",
  "yellow_triangularprism_pos=getpos('yellow triangularprism')",
  "moveto(yellow_triangularprism_pos)",
  "pick()",
  "blue_hexagonalprism_left=getpos('blue hexagonalprism','left')",
  "moveto(blue_hexagonalprism_left)",
  "place()",
  "orange_cylinder_pos=getpos('orange cylinder')",
  "moveto(orange_cylinder_pos)",
  "pick()",
  "blue_hexagonalprism_top=getpos('blue hexagonalprism','top')",
  "moveto(blue_hexagonalprism_top)",
  "place()"
 ],
 "task_horizon": 6
}
"#;
