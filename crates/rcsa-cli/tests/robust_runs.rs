//! Runs that must not depend on the machine they meet: the same bytes whatever the thread
//! count, a clean stop on Ctrl-C or SIGTERM (no temporary file left, exit 130), and a result
//! name taken by a directory refused before the sweep.

mod common;

use std::path::Path;
use std::process::{Command, Stdio};
use std::time::{Duration, Instant};

use common::{example, scratch, text};

/// The data files of a run: every CSV (outputs and conditioning), by name.
fn csv_files(dir: &Path) -> Vec<(String, Vec<u8>)> {
    let mut files: Vec<(String, Vec<u8>)> = std::fs::read_dir(dir)
        .unwrap()
        .map(|e| e.unwrap().path())
        .filter(|p| p.extension().is_some_and(|e| e == "csv"))
        .map(|p| {
            (
                p.file_name().unwrap().to_string_lossy().to_string(),
                std::fs::read(&p).unwrap(),
            )
        })
        .collect();
    files.sort();
    files
}

/// Every reduction of a sweep is ordered, and cached stages are computed at a canonical pose:
/// one, two and eight threads write the same bytes on every bundled machine.
#[test]
fn thread_counts_give_the_same_bytes_on_every_bundled_machine() {
    for machine in ["three_axis_column.yaml", "five_axis_trunnion.yaml", "gantry.yaml"] {
        let tmp = scratch("threads");
        let mut reference: Option<Vec<(String, Vec<u8>)>> = None;
        for threads in ["1", "2", "8"] {
            let out = tmp.path().join(threads);
            let o = Command::new(env!("CARGO_BIN_EXE_rcsa"))
                .args(["run", &example(machine), "--quiet", "--threads", threads, "--out"])
                .arg(&out)
                .output()
                .unwrap();
            assert_eq!(o.status.code(), Some(0), "{machine}, {threads} threads: {}", text(&o));
            let files = csv_files(&out);
            assert!(files.len() >= 2, "{machine}: {files:?}");
            match &reference {
                None => reference = Some(files),
                Some(r) => {
                    for ((name, a), (_, b)) in r.iter().zip(&files) {
                        assert!(a == b, "{machine}: {name} differs between 1 and {threads} threads");
                    }
                    assert_eq!(r.len(), files.len());
                }
            }
        }
    }
}

/// A signal during the sweep: exit 130, a message, and no file at all in the output directory
/// (every result was still a temporary file).
#[test]
fn a_signal_stops_the_sweep_and_removes_its_temporary_files() {
    for signal in ["-INT", "-TERM"] {
        let tmp = scratch("signal");
        let out = tmp.path().join("out");
        let child = Command::new(env!("CARGO_BIN_EXE_rcsa"))
            .args([
                "run",
                &example("three_axis_column.yaml"),
                "--quiet",
                "--positions",
                "x=-0.2:0.2:12,y=-0.2:0.2:12,z=0.1:0.6:4",
                "--out",
            ])
            .arg(&out)
            .stdout(Stdio::piped())
            .stderr(Stdio::piped())
            .spawn()
            .unwrap();
        // The temporary files appear once the build is done and the sweep starts.
        let started = Instant::now();
        while !out.join("conditioning.csv.tmp").exists() {
            assert!(started.elapsed() < Duration::from_secs(120), "the sweep never started");
            std::thread::sleep(Duration::from_millis(20));
        }
        let kill = Command::new("kill")
            .args([signal, &child.id().to_string()])
            .status()
            .unwrap();
        assert!(kill.success());
        let o = child.wait_with_output().unwrap();
        let t = text(&o);
        assert_eq!(o.status.code(), Some(130), "{signal}: {t}");
        assert!(
            t.contains("interrupted after") && t.contains("of 576 poses"),
            "{signal}: {t}"
        );
        let left: Vec<String> = std::fs::read_dir(&out)
            .unwrap()
            .map(|e| e.unwrap().file_name().to_string_lossy().to_string())
            .collect();
        assert!(left.is_empty(), "{signal}: left behind: {left:?}");
    }
}

/// A directory where a result file goes is refused before the build and the sweep.
#[test]
fn a_directory_in_the_way_of_a_result_is_refused_first() {
    let tmp = scratch("in-the-way");
    let out = tmp.path().join("out");
    for name in ["tool_point.csv", "report.md"] {
        std::fs::create_dir_all(out.join(name)).unwrap();
        let o = Command::new(env!("CARGO_BIN_EXE_rcsa"))
            .args(["run", &example("three_axis_column.yaml"), "--quiet", "--out"])
            .arg(&out)
            .output()
            .unwrap();
        let t = text(&o);
        assert_eq!(o.status.code(), Some(2), "{t}");
        assert!(
            t.contains(name) && t.contains("a directory of that name is in the way of a result file"),
            "{t}"
        );
        // Refused before the sweep: nothing but the directory is there.
        let entries: Vec<_> = std::fs::read_dir(&out).unwrap().collect();
        assert_eq!(entries.len(), 1, "{entries:?}");
        std::fs::remove_dir(out.join(name)).unwrap();
    }
}
