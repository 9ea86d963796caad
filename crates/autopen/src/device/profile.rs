//! From a machine profile ([`crate::machine::Machine`]) to what the device side needs: the
//! simulator's configuration (limits, work area, link, pen model) and the streamer's pen
//! commands (as the G-code emitter writes them, dwell included).

use super::sim::planner::Limits;
use super::sim::{Dialect, SimConfig};
use super::stream::PenCommands;
use crate::geom::Point;
use crate::machine::{self, Machine};

/// The simulator's dialect for a profile's.
pub fn dialect(m: &Machine) -> Dialect {
    match m.dialect {
        machine::Dialect::Grbl => Dialect::Grbl,
        machine::Dialect::Marlin => Dialect::Marlin,
    }
}

pub use crate::gcode::check::pen_model;

fn dwell_line(m: &Machine, seconds: f64) -> Option<String> {
    (seconds > 0.0).then(|| match m.dialect {
        machine::Dialect::Grbl => format!("G4 P{seconds:.3}"),
        machine::Dialect::Marlin => format!("G4 P{:.0}", seconds * 1000.0),
    })
}

/// The pen commands of a profile, each followed by its dwell.
pub fn pen_commands(m: &Machine) -> PenCommands {
    let mut up = m.pen.up.clone();
    up.extend(dwell_line(m, m.pen.up_dwell));
    let mut down = m.pen.down.clone();
    down.extend(dwell_line(m, m.pen.down_dwell));
    PenCommands {
        up,
        down,
        model: pen_model(m),
    }
}

/// A simulator that plays this machine: its dialect, baud, limits, homing, pen and a work
/// area with soft limits (Z free within ±50 mm).
pub fn sim_config(m: &Machine) -> SimConfig {
    let map = m.bed_to_machine();
    let a = map.apply(Point::ZERO);
    let b = map.apply(Point::new(m.area.width, m.area.height));
    let base = SimConfig::default();
    SimConfig {
        dialect: dialect(m),
        limits: Limits {
            max_rate: [
                m.motion.max_feed[0],
                m.motion.max_feed[1],
                base.limits.max_rate[2],
            ],
            accel: [
                m.motion.acceleration[0],
                m.motion.acceleration[1],
                base.limits.accel[2],
            ],
            junction_deviation: m.motion.junction_deviation,
        },
        baud: m.baud,
        travel_min: [a.x.min(b.x), a.y.min(b.y), -50.0],
        travel_max: [a.x.max(b.x), a.y.max(b.y), 50.0],
        soft_limits: true,
        homing: m.homing,
        pen: pen_model(m),
        ..base
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::machine::PenModel;

    #[test]
    fn builtin_profiles_map_to_pen_models() {
        let servo = Machine::load("grbl-servo").unwrap();
        assert_eq!(
            pen_model(&servo),
            PenModel::Spindle {
                down_s: 30.0,
                up_s: None
            }
        );
        let pc = pen_commands(&servo);
        assert_eq!(pc.up, vec!["M5".to_string(), "G4 P0.100".to_string()]);
        let z = Machine::load("grbl-z").unwrap();
        assert_eq!(pen_model(&z), PenModel::ZBelow(1.5));
        let marlin = Machine::load("marlin-servo").unwrap();
        assert_eq!(
            pen_model(&marlin),
            PenModel::Servo {
                down: 40.0,
                up: 90.0
            }
        );
        assert_eq!(sim_config(&marlin).dialect, Dialect::Marlin);
        let c = sim_config(&servo);
        assert_eq!(c.travel_max[0], 300.0);
        assert_eq!(c.limits.accel[0], 800.0);
    }
}
