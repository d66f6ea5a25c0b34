//! PURE: MAVLink's routing rule for what the daemon passes from one of its links to the other
//! (<https://mavlink.io/en/guide/routing.html>, "Routing Detail"): a broadcast goes on; an
//! addressed message goes on to a link only where its addressee has been seen. On the flight
//! controller's link that is: another system once a frame of that system came from there; a
//! component of the vehicle's own system (the daemon's) once a frame of that very component
//! came from there ("non-broadcast messages must only be sent (or forwarded) to known
//! destinations"). Component 0 of a system is the whole system. A message the daemon cannot
//! decode has no target it can read and goes on as a broadcast.
//!
//! [`Seen`] is what one link has shown (plain bits, filled from each accepted frame's header);
//! [`passes`] is the rule. The receivers keep one [`Seen`] per link and ask [`passes`] of the
//! other link's before they forward.

/// The `(system, component)` pairs seen on one link (sources of accepted frames).
#[derive(Clone)]
pub struct Seen {
    /// One bit per (system, component): 256 × 256 bits.
    pairs: Box<[u64; 1024]>,
    /// One bit per system.
    systems: [u64; 4],
}

impl Default for Seen {
    fn default() -> Self {
        Seen {
            pairs: Box::new([0; 1024]),
            systems: [0; 4],
        }
    }
}

impl std::fmt::Debug for Seen {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        let systems: Vec<u8> = (0..=255u8).filter(|&s| self.system(s)).collect();
        f.debug_struct("Seen").field("systems", &systems).finish()
    }
}

impl Seen {
    /// A frame from `system`/`component` came over this link.
    pub fn saw(&mut self, system: u8, component: u8) {
        let k = usize::from(system) << 8 | usize::from(component);
        self.pairs[k >> 6] |= 1 << (k & 63);
        self.systems[usize::from(system >> 6)] |= 1 << (system & 63);
    }

    /// Whether a frame of `system` (any component) came over this link.
    pub fn system(&self, system: u8) -> bool {
        self.systems[usize::from(system >> 6)] & 1 << (system & 63) != 0
    }

    /// Whether a frame of `system`/`component` came over this link.
    pub fn component(&self, system: u8, component: u8) -> bool {
        let k = usize::from(system) << 8 | usize::from(component);
        self.pairs[k >> 6] & 1 << (k & 63) != 0
    }
}

/// Whether a message addressed to `target` (`None`: no target fields, or none readable) goes
/// on to the link that has shown `seen`, from a router of system `own_system`.
pub fn passes(target: Option<(u8, u8)>, own_system: u8, seen: &Seen) -> bool {
    match target {
        None | Some((0, _)) => true,
        Some((s, 0)) => seen.system(s),
        Some((s, c)) if s == own_system => seen.component(s, c),
        Some((s, _)) => seen.system(s),
    }
}

/// `msg`'s target as [`passes`] reads it: `(target_system, target_component)` where the
/// message has them (component 0 where it names a system only).
pub fn target_of(msg: &crate::link::dialect::MavMessage) -> Option<(u8, u8)> {
    use mavlink::Message;
    msg.target_system_id()
        .map(|s| (s, msg.target_component_id().unwrap_or(0)))
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn seen_keeps_pairs_and_systems_apart() {
        let mut s = Seen::default();
        assert!(!s.system(1) && !s.component(1, 1));
        s.saw(1, 1);
        s.saw(255, 190);
        assert!(s.system(1) && s.component(1, 1));
        assert!(!s.component(1, 154) && !s.component(0, 1) && !s.system(2));
        assert!(s.system(255) && s.component(255, 190) && !s.component(255, 191));
        assert_eq!(format!("{s:?}"), "Seen { systems: [1, 255] }");
    }

    /// The routing page's rules, case by case, from the daemon (system 1) towards a flight
    /// controller's link that has shown 1/1 and a camera 1/100, and a second vehicle 2/1.
    #[test]
    fn addressed_messages_go_only_where_the_addressee_was_seen() {
        let mut fc = Seen::default();
        fc.saw(1, 1);
        fc.saw(1, 100);
        fc.saw(2, 1);
        let own = 1;
        // Broadcasts, and what names no target.
        assert!(passes(None, own, &fc));
        assert!(passes(Some((0, 0)), own, &fc));
        assert!(passes(Some((0, 77)), own, &fc));
        // The vehicle's own components: only those seen.
        assert!(passes(Some((1, 1)), own, &fc));
        assert!(passes(Some((1, 100)), own, &fc));
        assert!(!passes(Some((1, 77)), own, &fc));
        assert!(passes(Some((1, 0)), own, &fc));
        // Other systems: where the system was seen, any component.
        assert!(passes(Some((2, 1)), own, &fc));
        assert!(passes(Some((2, 50)), own, &fc));
        assert!(!passes(Some((42, 1)), own, &fc));
        assert!(!passes(Some((42, 0)), own, &fc));
        // Nothing seen yet: only broadcasts.
        let none = Seen::default();
        assert!(passes(None, own, &none) && !passes(Some((1, 1)), own, &none));
    }
}
