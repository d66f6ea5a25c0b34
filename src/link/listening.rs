//! PURE: how `leeway-sitl` says where its MAVLink endpoint listens (it opens port 0, so only
//! it knows): one stdout line, [`SITL_LISTENING`] then the address. The SITL prints it and
//! whatever starts the SITL (the flight harness, the benchmarks) reads it, so it lives below
//! both, beside the addresses it announces.

/// The first line `leeway-sitl` prints on stdout, followed by the address it listens on.
pub const SITL_LISTENING: &str = "leeway-sitl listening on ";

/// The line `leeway-sitl` prints once it listens on `addr`.
pub fn listening_line(addr: impl std::fmt::Display) -> String {
    format!("{SITL_LISTENING}{addr}")
}

/// The address a [`listening_line`] announces (`None`: another line).
pub fn listening_address(line: &str) -> Option<&str> {
    line.strip_prefix(SITL_LISTENING).map(str::trim)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn the_announced_address_reads_back_and_other_lines_are_not_one() {
        let line = listening_line("127.0.0.1:40312");
        assert_eq!(line, "leeway-sitl listening on 127.0.0.1:40312");
        assert_eq!(listening_address(&line), Some("127.0.0.1:40312"));
        assert_eq!(
            listening_address(&format!("{line}\r")),
            Some("127.0.0.1:40312")
        );
        assert_eq!(listening_address("simulated 12.0 s: 3 setpoints"), None);
    }
}
