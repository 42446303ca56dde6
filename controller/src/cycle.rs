//! The cycle view: what every later stage of the cycle reads, computed once from the checked
//! frame. Forward kinematics of both arms (fingertip and palm poses) and each arm's grasp point
//! and target, located by the task's spec.

use crate::gate::CheckedFrame;
use crate::phase::Side;
use crate::task::spec::TaskSpec;
use marc_ik::pose::Pose;
use marc_ik::{ArmModel, LinkFrames, ToolFrame};

/// One cycle's checked frame with its derived facts (base frame, m).
#[derive(Clone, Copy, Debug)]
pub struct CycleView<'f> {
    /// The frame the gate passed.
    pub frame: CheckedFrame<'f>,
    /// Fingertip-centre pose of each arm, `[left, right]`.
    pub tips: [Pose<f32>; 2],
    /// Palm-centre pose of each arm.
    pub palms: [Pose<f32>; 2],
    /// Each arm's grasp point ([`crate::task::spec::ArmSpec::grasp_point`]).
    pub objects: [[f32; 3]; 2],
    /// Each arm's target ([`crate::task::spec::ArmSpec::target_slot`]).
    pub targets: [[f32; 3]; 2],
    /// Each arm's link frames at the frame's joint angles (the safety filter's assembly uses
    /// them too: forward kinematics once per cycle).
    pub links: [LinkFrames<f32>; 2],
}

impl<'f> CycleView<'f> {
    /// Forward kinematics once per arm, then the grasp points and targets of `spec`.
    pub fn new(frame: CheckedFrame<'f>, arms: &[ArmModel<f32>; 2], spec: &TaskSpec) -> Self {
        let f = frame.get();
        let fk = Side::ALL.map(|s| s.of(arms).frames(s.of(&f.arm_q)));
        let tips = fk.each_ref().map(|k| k.tool(ToolFrame::Fingertips));
        let palms = fk.each_ref().map(|k| k.tool(ToolFrame::Palm));
        let objects_in_frame = f.objects.map(|o| (o.position, o.rotation));
        let point = |v: &nalgebra::Vector3<f32>| [v.x, v.y, v.z];
        let objects = Side::ALL.map(|side| {
            let partner = point(&side.other().of(&tips).translation.vector);
            spec.arm(side).grasp_point.locate(&objects_in_frame, &f.targets, partner)
        });
        let targets =
            Side::ALL.map(|side| f.targets.get(spec.arm(side).target_slot).copied().unwrap_or([0.0; 3]));
        CycleView { frame, tips, palms, objects, targets, links: fk }
    }

    /// Arm `side`'s fingertip centre, m.
    pub fn tip(&self, side: Side) -> [f32; 3] {
        let v = side.of(&self.tips).translation.vector;
        [v.x, v.y, v.z]
    }
}
