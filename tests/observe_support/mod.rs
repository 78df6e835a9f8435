//! What the recording and the live view of a simulator session must carry (shared by
//! tests/observe_mcap.rs and tests/observe_live.rs; written out here, not taken from the code,
//! so that a channel the code drops fails both tests).

/// Every channel of a simulator session.
pub const SIM_TOPICS: [&str; 15] = [
    "/session",
    "/epuck/ir",
    "/epuck/camera",
    "/ais/cycle",
    "/ais/matrices",
    "/ais/p_image",
    "/ais/c_image",
    "/robot/wheels",
    "/link/timing",
    "/run/start",
    "/run/end",
    "/tf",
    "/sim/bodies",
    "/sim/trail",
    "/sim/world",
];
