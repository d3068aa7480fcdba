//! Bases and joints: how the root link is carried and how every other link hangs from its parent.

use super::Mimic;
use crate::error::{CoreError, Result};
use crate::geometry::{Iso, V3};
use nalgebra::Unit;

#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum BaseKind {
    /// Root link fixed at `base_pose` (manipulators).
    Fixed,
    /// x, y translation in the plane.
    Planar2,
    /// x, y, theta (rotation about z).
    Planar3,
    /// x, y, z, roll, pitch, yaw.
    Free6,
}

impl BaseKind {
    pub fn dof(self) -> usize {
        match self {
            BaseKind::Fixed => 0,
            BaseKind::Planar2 => 2,
            BaseKind::Planar3 => 3,
            BaseKind::Free6 => 6,
        }
    }
    pub const ALL: [BaseKind; 4] = [BaseKind::Fixed, BaseKind::Planar2, BaseKind::Planar3, BaseKind::Free6];
    /// Other spellings `parse` accepts (PMPL's names among them).
    pub const ALIASES: [(&'static str, BaseKind); 4] =
        [("planar_translational", BaseKind::Planar2), ("planar3", BaseKind::Planar3), ("free6", BaseKind::Free6), ("volumetric", BaseKind::Free6)];

    pub fn name(self) -> &'static str {
        match self {
            BaseKind::Fixed => "fixed",
            BaseKind::Planar2 => "planar2",
            BaseKind::Planar3 => "planar",
            BaseKind::Free6 => "free",
        }
    }

    pub fn parse(s: &str) -> Result<Self> {
        let named = Self::ALL.into_iter().find(|b| b.name() == s);
        named.or_else(|| Self::ALIASES.iter().find(|a| a.0 == s).map(|a| a.1)).ok_or_else(|| {
            let valid: Vec<&str> = Self::ALL.iter().map(|b| b.name()).chain(Self::ALIASES.iter().map(|a| a.0)).collect();
            CoreError::robot("base", s, format!("unknown base kind (valid: {})", valid.join(", ")))
        })
    }
    pub fn is_planar(self) -> bool {
        matches!(self, BaseKind::Planar2 | BaseKind::Planar3)
    }
}

#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum JointKind {
    Revolute,
    Continuous,
    Prismatic,
    Fixed,
}

impl JointKind {
    pub const ALL: [JointKind; 4] = [JointKind::Revolute, JointKind::Continuous, JointKind::Prismatic, JointKind::Fixed];

    pub fn name(self) -> &'static str {
        match self {
            JointKind::Revolute => "revolute",
            JointKind::Continuous => "continuous",
            JointKind::Prismatic => "prismatic",
            JointKind::Fixed => "fixed",
        }
    }

    pub fn parse(s: &str) -> Result<Self> {
        Self::ALL.into_iter().find(|j| j.name() == s).ok_or_else(|| {
            let valid: Vec<&str> = Self::ALL.iter().map(|j| j.name()).collect();
            CoreError::robot("joint.type", s, format!("unsupported joint type (valid: {})", valid.join(", ")))
        })
    }

    /// Does the joint have limits (revolute or prismatic)?
    pub fn is_bounded(self) -> bool {
        matches!(self, JointKind::Revolute | JointKind::Prismatic)
    }

    pub fn is_movable(self) -> bool {
        !matches!(self, JointKind::Fixed)
    }
}

pub struct Joint {
    pub name: String,
    pub parent: usize,
    pub child: usize,
    pub kind: JointKind,
    pub origin: Iso,
    pub axis: Unit<V3>,
    pub post: Iso,
    pub lower: f64,
    pub upper: f64,
    /// A URDF `mimic`: this joint follows another one and adds no DOF.
    pub mimic: Option<Mimic>,
    /// A movable joint held at one value (an SRDF planning group's other joints): fixed for
    /// kinematics, but not a weld for self-collision adjacency (its links are checked against
    /// the links beyond it as they were with the joint free).
    pub locked: bool,
}
