//! The link/joint tree of a URDF, checked: unique names, joints between existing links, one parent
//! per link, exactly one root, no cycles.

use std::collections::BTreeMap;

use marc_ik::FrameSpec;

use super::error::{ElementKind, JointEnd, RobotError};
use super::types::{JointInfo, JointKind};

/// The checked tree. Indices refer to the document order of links and joints.
#[derive(Clone, Debug)]
pub(crate) struct Tree {
    pub(crate) links: Vec<String>,
    pub(crate) joints: Vec<JointInfo>,
    link_index: BTreeMap<String, usize>,
    joint_index: BTreeMap<String, usize>,
    /// The joint whose child each link is (`None` for the root).
    parent_joint: Vec<Option<usize>>,
    pub(crate) root: usize,
}

impl Tree {
    /// Indexes names and checks that every joint connects existing links, each link has at most
    /// one parent joint, and names are unique. Root and cycle checks come later
    /// ([`check_rooted`](Self::check_rooted)), after the caller has checked the names it needs,
    /// so a missing arm joint is reported as such rather than as a second root.
    pub(crate) fn new(links: Vec<String>, joints: Vec<JointInfo>) -> Result<Self, RobotError> {
        let mut link_index = BTreeMap::new();
        for (i, name) in links.iter().enumerate() {
            if link_index.insert(name.clone(), i).is_some() {
                return Err(RobotError::DuplicateName { kind: ElementKind::Link, name: name.clone() });
            }
        }
        let mut joint_index = BTreeMap::new();
        for (i, j) in joints.iter().enumerate() {
            if joint_index.insert(j.name.clone(), i).is_some() {
                return Err(RobotError::DuplicateName { kind: ElementKind::Joint, name: j.name.clone() });
            }
        }
        let mut parent_joint: Vec<Option<usize>> = vec![None; links.len()];
        for (ji, j) in joints.iter().enumerate() {
            let missing = |name: &str| RobotError::MissingLink {
                name: name.to_owned(),
                referenced_by: Some(j.name.clone()),
            };
            if !link_index.contains_key(&j.parent) {
                return Err(missing(&j.parent));
            }
            let child = *link_index.get(&j.child).ok_or_else(|| missing(&j.child))?;
            if let Some(slot) = parent_joint.get_mut(child) {
                if let Some(previous) = *slot {
                    let first = joints.get(previous).map(|p| p.name.clone()).unwrap_or_default();
                    return Err(RobotError::MultipleParents {
                        link: j.child.clone(),
                        joints: [first, j.name.clone()],
                    });
                }
                *slot = Some(ji);
            }
        }
        Ok(Self { links, joints, link_index, joint_index, parent_joint, root: 0 })
    }

    /// Checks that exactly one link is parentless and that every link descends from it (no
    /// cycles); records the root.
    pub(crate) fn check_rooted(&mut self) -> Result<(), RobotError> {
        let roots: Vec<usize> = (0..self.links.len()).filter(|&i| self.parent_joint[i].is_none()).collect();
        match roots.as_slice() {
            [] => return Err(RobotError::NoRoot),
            [root] => self.root = *root,
            _ => {
                return Err(RobotError::MultipleRoots {
                    links: roots.iter().map(|&i| self.links[i].clone()).collect(),
                });
            }
        }
        // With one parent per link, a link that does not reach the root within `n` steps up
        // sits on or below a cycle.
        let n = self.links.len();
        for start in &self.links {
            let mut link = start.as_str();
            let mut steps = 0;
            while let Some(j) = self.parent_joint_of(link) {
                steps += 1;
                if steps > n {
                    return Err(RobotError::Cycle { link: start.clone() });
                }
                link = &j.parent;
            }
        }
        Ok(())
    }

    /// The root link's name.
    pub(crate) fn root_name(&self) -> &str {
        &self.links[self.root]
    }

    /// True when a link of that name exists.
    pub(crate) fn has_link(&self, name: &str) -> bool {
        self.link_index.contains_key(name)
    }

    /// The joint of that name.
    pub(crate) fn joint(&self, name: &str) -> Result<&JointInfo, RobotError> {
        self.joint_index
            .get(name)
            .and_then(|&i| self.joints.get(i))
            .ok_or_else(|| RobotError::MissingJoint { name: name.to_owned() })
    }

    /// The joint whose child `link` is (`None` for the root or an unknown link).
    pub(crate) fn parent_joint_of(&self, link: &str) -> Option<&JointInfo> {
        let li = *self.link_index.get(link)?;
        self.parent_joint[li].and_then(|j| self.joints.get(j))
    }

    /// The joints from `ancestor` down to `link`, top first. Errors with
    /// [`RobotError::NotAChain`] when `ancestor` is not above `link` (naming the joint just above
    /// `link`, whose parent is where the chain should have continued; [`RobotError::NotBelow`]
    /// when `link` is the root), and with [`RobotError::MissingLink`] for unknown names. Requires [`check_rooted`](Self::check_rooted).
    pub(crate) fn path(&self, ancestor: &str, link: &str) -> Result<Vec<&JointInfo>, RobotError> {
        for name in [ancestor, link] {
            if !self.has_link(name) {
                return Err(RobotError::MissingLink { name: name.to_owned(), referenced_by: None });
            }
        }
        let mut path = Vec::new();
        let mut current = link;
        while current != ancestor {
            match self.parent_joint_of(current) {
                Some(j) => {
                    path.push(j);
                    current = &j.parent;
                }
                None => {
                    // Reached the root without passing `ancestor`.
                    return Err(match path.first() {
                        Some(first) => RobotError::NotAChain {
                            joint: first.name.clone(),
                            end: JointEnd::Parent,
                            found: first.parent.clone(),
                            expected: ancestor.to_owned(),
                        },
                        // `link` is the root itself.
                        None => RobotError::NotBelow { link: link.to_owned(), ancestor: ancestor.to_owned() },
                    });
                }
            }
            if path.len() > self.joints.len() {
                return Err(RobotError::Cycle { link: link.to_owned() });
            }
        }
        path.reverse();
        Ok(path)
    }

    /// The fixed transform from `ancestor` to `link`: every joint between them must be fixed.
    pub(crate) fn fixed_transform(&self, ancestor: &str, link: &str) -> Result<FrameSpec, RobotError> {
        let path = self.path(ancestor, link)?;
        let mut frames = Vec::with_capacity(path.len());
        for j in &path {
            if j.kind != JointKind::Fixed {
                return Err(RobotError::WrongJointType {
                    joint: j.name.clone(),
                    expected: JointKind::Fixed,
                    found: j.kind,
                });
            }
            frames.push(j.origin);
        }
        Ok(super::frames::compose(&frames))
    }

    /// The frame of `link` relative to the root with every joint at 0.
    pub(crate) fn zero_pose(&self, link: &str) -> Result<FrameSpec, RobotError> {
        let path = self.path(self.root_name(), link)?;
        let frames: Vec<FrameSpec> = path.iter().map(|j| j.origin).collect();
        Ok(super::frames::compose(&frames))
    }
}
