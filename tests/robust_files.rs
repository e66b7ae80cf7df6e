//! Hostile files (issue 24, item 4): the one input reader opens first (non-blocking), checks the
//! opened descriptor and reads at most the limit, so a path swapped between a check and the open
//! can neither block nor be read past the limit. Tests named by class (`hang_`, `memory_`).

mod common;

use common::{mkfifo, tmp};
use hydroring::harness::files::{read_bytes, read_text, MAX_FILE_BYTES};
use std::path::PathBuf;
use std::sync::atomic::{AtomicBool, Ordering};
use std::sync::Arc;
use std::time::{Duration, Instant};

/// A path swapped between a regular file and a FIFO (no writer) by another thread, read 2000
/// times: every read returns (the text, or "not a regular file") and none waits on the FIFO.
/// Before the fix (metadata, then open) about 1 read in 800 blocked forever.
#[test]
fn hang_path_swapped_to_a_fifo_between_check_and_open() {
    let d = tmp("swap");
    let (file, fifo, target) = (d.join("f"), d.join("p"), d.join("s.toml"));
    if !mkfifo(&fifo) {
        eprintln!("no mkfifo: nothing to check");
        return;
    }
    std::fs::write(&file, "x = 1\n").unwrap();
    let stop = Arc::new(AtomicBool::new(false));
    let swapper = {
        let (stop, file, fifo, target) = (stop.clone(), file.clone(), fifo.clone(), target.clone());
        std::thread::spawn(move || {
            // Hard links keep both originals: `target` is alternately each of them.
            while !stop.load(Ordering::Relaxed) {
                for src in [&file, &fifo] {
                    let tmp = target.with_extension("new");
                    let _ = std::fs::remove_file(&tmp);
                    std::fs::hard_link(src, &tmp).unwrap();
                    std::fs::rename(&tmp, &target).unwrap();
                }
            }
        })
    };
    let (done, t0) = (Arc::new(AtomicBool::new(false)), Instant::now());
    let watchdog = {
        let done = done.clone();
        std::thread::spawn(move || {
            while !done.load(Ordering::Relaxed) {
                if t0.elapsed() > Duration::from_secs(60) {
                    eprintln!("a read blocked");
                    std::process::abort();
                }
                std::thread::sleep(Duration::from_millis(50));
            }
        })
    };
    let (mut texts, mut refused) = (0, 0);
    for _ in 0..2000 {
        match read_text(&target) {
            Ok(t) => {
                assert_eq!(t, "x = 1\n");
                texts += 1;
            }
            Err(e) => {
                let m = e.to_string();
                assert!(
                    m.contains("not a regular file") || m.contains("No such file"),
                    "{m}"
                );
                refused += 1;
            }
        }
    }
    done.store(true, Ordering::Relaxed);
    stop.store(true, Ordering::Relaxed);
    swapper.join().unwrap();
    watchdog.join().unwrap();
    assert_eq!(texts + refused, 2000);
    eprintln!("{texts} texts, {refused} refused in {:?}", t0.elapsed());
}

/// Devices and FIFOs are refused from the opened descriptor, without a read.
#[test]
fn memory_and_hang_devices_and_fifos_are_not_read() {
    let d = tmp("dev");
    let fifo = d.join("p");
    let mut paths = vec![PathBuf::from("/dev/zero"), d.clone()];
    if mkfifo(&fifo) {
        paths.push(fifo);
    }
    for p in paths {
        let e = read_bytes(&p, 10).unwrap_err().to_string();
        assert!(e.contains("not a regular file"), "{}: {e}", p.display());
    }
}

/// A file larger than the limit is refused before it is read; one at the limit is read whole.
#[test]
fn memory_reads_stop_at_the_limit() {
    let d = tmp("limit");
    let p = d.join("big");
    std::fs::write(&p, vec![b'a'; 1001]).unwrap();
    let e = read_bytes(&p, 1000).unwrap_err().to_string();
    assert!(
        e.contains("1001 bytes exceeds the limit of 1000 bytes"),
        "{e}"
    );
    assert_eq!(read_bytes(&p, 1001).unwrap().len(), 1001);
    assert_eq!(MAX_FILE_BYTES, 4 << 20);
}
