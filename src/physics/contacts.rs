//! Contact bookkeeping: what a robot touched, when, and how often.

/// What a robot touched.
#[derive(Clone, Copy, Debug, PartialEq, Eq, PartialOrd, Ord, Hash)]
pub enum ContactOther {
    /// A ground-truth shelf, by index into `World::shelves`.
    Shelf(usize),
    /// A free-standing obstacle, by index into `World::obstacles`.
    Obstacle(usize),
    /// A boundary wall (0..4: bottom, top, left, right).
    Wall(usize),
    /// Another robot, by its index in the simulation.
    Robot(usize),
}

/// The start of a contact (the two shapes came within the contact distance after being apart).
/// A robot–robot contact is reported once for each of the two robots.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct ContactEvent {
    /// Simulation time at the end of the step that detected it (s).
    pub time: f64,
    pub robot: usize,
    pub other: ContactOther,
}

/// Per-robot contact counters. A contact that lasts many steps counts once in the `*_contacts`
/// fields and once per step in `steps_in_contact`.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq)]
pub struct ContactStats {
    /// Contact starts with shelves, obstacles and walls.
    pub static_contacts: u64,
    /// Contact starts with other robots.
    pub robot_contacts: u64,
    /// Physics steps during which the robot touched anything.
    pub steps_in_contact: u64,
}

impl ContactStats {
    pub fn total(&self) -> u64 {
        self.static_contacts + self.robot_contacts
    }
}
