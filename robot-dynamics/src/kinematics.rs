//! Forward kinematics, the frame Jacobian and its time derivative.
//!
//! Jacobian convention (Pinocchio's `LOCAL_WORLD_ALIGNED`): for a point `p` fixed on a body, the
//! 6 x N matrix `J` maps `q-dot` to `[p-dot; omega]`, the linear velocity of the point and the
//! angular velocity of the body, both in world (base) coordinates. Its time derivative `J-dot`
//! gives the classical acceleration `[p-ddot; omega-dot] = J q-ddot + J-dot q-dot`; `J-dot q-dot`
//! is the acceleration bias of the point (the paper's `J_o-dot q-dot` in equations (3)-(8)).

use nalgebra::{Isometry3, SMatrix, SVector, Vector3, Vector6};

use super::chain::{Chain, FrameId, FrameParent, JointKind, Workspace};
use super::spatial::{ang, lin, motion_cross, stack};

impl<const N: usize> Chain<N> {
    /// Forward kinematics: the world pose of every body at `q`.
    ///
    /// Fills the workspace's poses and joint motion subspaces; the result borrows the workspace.
    pub fn forward_kinematics<'w>(
        &self,
        ws: &'w mut Workspace<N>,
        q: &SVector<f64, N>,
    ) -> &'w [Isometry3<f64>; N] {
        self.kinematics_pass(ws, q);
        &ws.pose
    }

    /// Poses and world-frame motion subspaces `S_k` (reference point at the world origin).
    pub(crate) fn kinematics_pass(&self, ws: &mut Workspace<N>, q: &SVector<f64, N>) {
        let mut parent = Isometry3::identity();
        for k in 0..N {
            let joint = &self.joints[k];
            let pose = parent * joint.transform(q[k]);
            let axis = pose.rotation * joint.axis.into_inner();
            ws.motion[k] = match joint.kind {
                JointKind::Revolute => stack(&pose.translation.vector.cross(&axis), &axis),
                JointKind::Prismatic => stack(&axis, &Vector3::zeros()),
            };
            ws.pose[k] = pose;
            parent = pose;
        }
    }

    /// Spatial body velocities `v_k` and `S-dot_k = v_k x S_k`; needs [`Self::kinematics_pass`].
    pub(crate) fn velocity_pass(&self, ws: &mut Workspace<N>, qd: &SVector<f64, N>) {
        let mut v = Vector6::zeros();
        for k in 0..N {
            v += ws.motion[k] * qd[k];
            ws.velocity[k] = v;
            ws.motion_rate[k] = motion_cross(&v, &ws.motion[k]);
        }
    }

    /// World pose of a frame with an extra `offset` (the offset is given in the frame).
    ///
    /// The result is `T_world_frame(q) * offset`; use `Isometry3::identity()` for the frame itself,
    /// a translation for, e.g., the object's centre of mass above `tray_surface`.
    pub fn frame_placement(
        &self,
        ws: &mut Workspace<N>,
        q: &SVector<f64, N>,
        frame: FrameId,
        offset: &Isometry3<f64>,
    ) -> Isometry3<f64> {
        self.kinematics_pass(ws, q);
        self.frame_pose_from_workspace(ws, frame, offset)
    }

    pub(crate) fn frame_pose_from_workspace(
        &self,
        ws: &Workspace<N>,
        frame: FrameId,
        offset: &Isometry3<f64>,
    ) -> Isometry3<f64> {
        let f = &self.frames[frame.0];
        match f.parent {
            FrameParent::Base => f.placement * offset,
            FrameParent::Body(k) => ws.pose[k] * f.placement * offset,
        }
    }

    /// Number of joints that move a frame (the body index + 1, 0 on the base).
    fn supporting_joints(&self, frame: FrameId) -> usize {
        match self.frames[frame.0].parent {
            FrameParent::Base => 0,
            FrameParent::Body(k) => k + 1,
        }
    }

    /// Geometric Jacobian `J` (6 x N) of the point at `offset` in `frame`, `LOCAL_WORLD_ALIGNED`.
    ///
    /// Rows 0..3: linear velocity of the point in world coordinates (m/s per joint velocity);
    /// rows 3..6: angular velocity in world coordinates. Columns of joints after the frame's body
    /// are zero.
    pub fn frame_jacobian(
        &self,
        ws: &mut Workspace<N>,
        q: &SVector<f64, N>,
        frame: FrameId,
        offset: &Isometry3<f64>,
    ) -> SMatrix<f64, 6, N> {
        self.kinematics_pass(ws, q);
        let p = self
            .frame_pose_from_workspace(ws, frame, offset)
            .translation
            .vector;
        self.jacobian_from_workspace(ws, frame, &p)
    }

    /// `J` of the world point `p` fixed on `frame`'s body; needs the kinematics pass.
    fn jacobian_from_workspace(
        &self,
        ws: &Workspace<N>,
        frame: FrameId,
        p: &Vector3<f64>,
    ) -> SMatrix<f64, 6, N> {
        let mut j = SMatrix::<f64, 6, N>::zeros();
        for k in 0..self.supporting_joints(frame) {
            let s = &ws.motion[k];
            let w = ang(s);
            j.fixed_view_mut::<6, 1>(0, k)
                .copy_from(&stack(&(lin(s) + w.cross(p)), &w));
        }
        j
    }

    /// Time derivative `J-dot` (6 x N) of [`Self::frame_jacobian`] along `q-dot`.
    ///
    /// Same rows and frame as `J`; `J-dot q-dot` is the classical acceleration of the point (and the
    /// angular acceleration of the body) at `q-ddot = 0`.
    pub fn frame_jacobian_time_derivative(
        &self,
        ws: &mut Workspace<N>,
        q: &SVector<f64, N>,
        qd: &SVector<f64, N>,
        frame: FrameId,
        offset: &Isometry3<f64>,
    ) -> SMatrix<f64, 6, N> {
        self.kinematics_pass(ws, q);
        self.velocity_pass(ws, qd);
        let p = self
            .frame_pose_from_workspace(ws, frame, offset)
            .translation
            .vector;
        self.jacobian_dot_from_workspace(ws, frame, &p)
    }

    /// `J-dot` of the world point `p` fixed on `frame`'s body; needs the velocity pass.
    fn jacobian_dot_from_workspace(
        &self,
        ws: &Workspace<N>,
        frame: FrameId,
        p: &Vector3<f64>,
    ) -> SMatrix<f64, 6, N> {
        let n = self.supporting_joints(frame);
        let mut jd = SMatrix::<f64, 6, N>::zeros();
        if n == 0 {
            return jd;
        }
        // Velocity of the point: v + omega x p of its body's spatial velocity.
        let vb = &ws.velocity[n - 1];
        let pd = lin(vb) + ang(vb).cross(p);
        for k in 0..n {
            let (s, sd) = (&ws.motion[k], &ws.motion_rate[k]);
            // d/dt (s_v + s_w x p) = sd_v + sd_w x p + s_w x p-dot.
            let linear = lin(sd) + ang(sd).cross(p) + ang(s).cross(&pd);
            jd.fixed_view_mut::<6, 1>(0, k)
                .copy_from(&stack(&linear, &ang(sd)));
        }
        jd
    }

    /// Acceleration bias `J-dot q-dot` of the point at `offset` in `frame` (classical, world axes).
    ///
    /// `[p-ddot; omega-dot]` at `q-ddot = 0`: rows 0..3 in m/s^2, rows 3..6 in rad/s^2.
    pub fn frame_acceleration_bias(
        &self,
        ws: &mut Workspace<N>,
        q: &SVector<f64, N>,
        qd: &SVector<f64, N>,
        frame: FrameId,
        offset: &Isometry3<f64>,
    ) -> Vector6<f64> {
        self.frame_jacobian_time_derivative(ws, q, qd, frame, offset) * qd
    }

    /// Placement, `J`, `J-dot`, velocity and acceleration bias of a frame point in one pass.
    ///
    /// The same values as [`Self::frame_placement`], [`Self::frame_jacobian`],
    /// [`Self::frame_jacobian_time_derivative`] and [`Self::frame_acceleration_bias`], for the
    /// per-stage parameters of a controller that needs all of them at one `(q, q-dot)`.
    pub fn frame_kinematics(
        &self,
        ws: &mut Workspace<N>,
        q: &SVector<f64, N>,
        qd: &SVector<f64, N>,
        frame: FrameId,
        offset: &Isometry3<f64>,
    ) -> FrameKinematics<N> {
        self.kinematics_pass(ws, q);
        self.velocity_pass(ws, qd);
        let placement = self.frame_pose_from_workspace(ws, frame, offset);
        let p = placement.translation.vector;
        let jacobian = self.jacobian_from_workspace(ws, frame, &p);
        let jacobian_time_derivative = self.jacobian_dot_from_workspace(ws, frame, &p);
        FrameKinematics {
            placement,
            velocity: jacobian * qd,
            acceleration_bias: jacobian_time_derivative * qd,
            jacobian,
            jacobian_time_derivative,
        }
    }
}

/// Kinematics of one frame point at `(q, q-dot)`, all in world axes (`LOCAL_WORLD_ALIGNED`).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct FrameKinematics<const N: usize> {
    /// World pose of the frame (with its offset).
    pub placement: Isometry3<f64>,
    /// Geometric Jacobian `J` (6 x N): rows `[linear velocity of the point; angular velocity]`.
    pub jacobian: SMatrix<f64, 6, N>,
    /// Its time derivative `J-dot` (6 x N).
    pub jacobian_time_derivative: SMatrix<f64, 6, N>,
    /// `J q-dot = [p-dot; omega]` (m/s, rad/s).
    pub velocity: Vector6<f64>,
    /// `J-dot q-dot = [p-ddot; omega-dot]` at `q-ddot = 0` (m/s^2, rad/s^2).
    pub acceleration_bias: Vector6<f64>,
}

#[cfg(test)]
mod tests {
    use nalgebra::{Isometry3, Vector2, Vector3};

    use super::super::dynamics::tests::{planar_arm, L1};

    #[test]
    fn planar_arm_tip_kinematics_match_closed_form() {
        let chain = planar_arm();
        let tip = chain.frame_id("tip").unwrap();
        let mut ws = chain.workspace();
        let (q, qd) = (
            Vector2::<f64>::new(0.4, -1.1),
            Vector2::<f64>::new(0.8, -0.6),
        );
        let l2 = 0.5;
        let (s1, c1) = q[0].sin_cos();
        let (s12, c12) = (q[0] + q[1]).sin_cos();
        let p = chain.frame_placement(&mut ws, &q, tip, &Isometry3::identity());
        let expected = Vector3::new(L1 * c1 + l2 * c12, L1 * s1 + l2 * s12, 0.0);
        assert!((p.translation.vector - expected).norm() < 1e-15);
        assert!((p.rotation.angle() - (q[0] + q[1]).abs()).abs() < 1e-15);

        let j = chain.frame_jacobian(&mut ws, &q, tip, &Isometry3::identity());
        // Linear rows x, y; angular row z.
        let j_expected = [
            [-L1 * s1 - l2 * s12, -l2 * s12],
            [L1 * c1 + l2 * c12, l2 * c12],
            [0.0, 0.0],
            [0.0, 0.0],
            [0.0, 0.0],
            [1.0, 1.0],
        ];
        for (r, row) in j_expected.iter().enumerate() {
            for (c, v) in row.iter().enumerate() {
                assert!((j[(r, c)] - v).abs() < 1e-15, "J[{r}, {c}]");
            }
        }
        // Classical acceleration at q-ddot = 0: the tip's centripetal terms.
        let w1 = qd[0];
        let w12 = qd[0] + qd[1];
        let a = Vector3::new(
            -L1 * c1 * w1 * w1 - l2 * c12 * w12 * w12,
            -L1 * s1 * w1 * w1 - l2 * s12 * w12 * w12,
            0.0,
        );
        let bias = chain.frame_acceleration_bias(&mut ws, &q, &qd, tip, &Isometry3::identity());
        assert!((bias.fixed_rows::<3>(0) - a).norm() < 1e-14);
        assert!(bias.fixed_rows::<3>(3).norm() < 1e-15);

        let all = chain.frame_kinematics(&mut ws, &q, &qd, tip, &Isometry3::identity());
        assert_eq!(all.placement, p);
        assert_eq!(all.jacobian, j);
        assert_eq!(all.acceleration_bias, bias);
        assert_eq!(all.velocity, j * qd);
        let jd =
            chain.frame_jacobian_time_derivative(&mut ws, &q, &qd, tip, &Isometry3::identity());
        assert_eq!(all.jacobian_time_derivative, jd);
    }
}
