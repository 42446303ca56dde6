//! The dynamic fidelity (placeholder until the physics adapter lands).

use super::{ObjectState, RobotState, World};
use marc_ik::Pose;

/// The physics side of a dynamic world.
#[derive(Clone, Debug)]
pub(crate) struct DynamicBackend {}

impl DynamicBackend {
    pub(crate) fn new(_world: &World) -> Self {
        DynamicBackend {}
    }
    pub(crate) fn reset(&mut self, _robot: &RobotState, _bodies: &[Pose<f64>], _objects: &[ObjectState]) {}
    pub(crate) fn period(&mut self, world: &mut World, dt: f64) {
        world.kinematic_period(dt);
    }
    pub(crate) fn attach(&mut self, _arm: usize, _i: usize) {}
    pub(crate) fn detach(&mut self, _arm: usize, _i: usize) {}
    pub(crate) fn sync_objects(&mut self, _objects: &[ObjectState]) {}
}
