//! The process's peak resident memory, for the bench's per-scene figure. Linux keeps it as
//! `VmHWM` in `/proc/self/status`, and writing `5` to `/proc/self/clear_refs` resets it to the
//! current resident size (Linux 4.0 and later). Elsewhere there is no figure.

/// Reset the peak to the current resident size; whether the system allowed it.
pub fn reset_peak() -> bool {
    std::fs::write("/proc/self/clear_refs", "5").is_ok()
}

/// The peak resident memory in bytes since the last reset (or the start).
pub fn peak() -> Option<u64> {
    let status = std::fs::read_to_string("/proc/self/status").ok()?;
    parse_hwm(&status)
}

/// `VmHWM:    1234 kB` as bytes.
fn parse_hwm(status: &str) -> Option<u64> {
    let line = status.lines().find(|l| l.starts_with("VmHWM:"))?;
    let mut words = line["VmHWM:".len()..].split_whitespace();
    let kb: u64 = words.next()?.parse().ok()?;
    (words.next() == Some("kB")).then_some(kb * 1024)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn reads_the_peak_from_a_status_file() {
        let status = "Name:\tarbor\nVmPeak:\t  99 kB\nVmHWM:\t    1234 kB\nVmRSS:\t 1000 kB\n";
        assert_eq!(parse_hwm(status), Some(1234 * 1024));
        assert_eq!(parse_hwm("VmHWM: 12 MB\n"), None);
        assert_eq!(parse_hwm("VmRSS: 12 kB\n"), None);
    }

    #[test]
    fn the_peak_grows_with_memory_touched_after_a_reset() {
        if !reset_peak() {
            eprintln!("no /proc/self/clear_refs here: nothing to check");
            return;
        }
        let before = peak().expect("a peak where it can be reset");
        // Zeroed memory is not resident until written: touch every page.
        let mut block = vec![0u8; 64 << 20];
        for i in (0..block.len()).step_by(4096) {
            block[i] = 1;
        }
        std::hint::black_box(&block);
        let after = peak().unwrap();
        assert!(after >= before + (60 << 20), "{before} -> {after}");
        drop(block);
    }
}
