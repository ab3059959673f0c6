# legged_gym's 48-value observation for a Unitree Go1 / A1 (rsl_rl's critic reads the same vector when no
# privileged observation is configured). Facts from legged_gym (leggedrobotics/legged_gym):
#   order      LeggedRobot.compute_observations without the height scan: base linear velocity | base angular
#              velocity | projected gravity | commands (vx, vy, yaw rate) | joint positions - default |
#              joint velocities | actions (the policy's output of the step before: "last actions")
#   scales     normalization.obs_scales lin_vel 2.0, ang_vel 0.25, dof_pos 1.0, dof_vel 0.05; commands_scale
#              (lin_vel, lin_vel, ang_vel) = (2.0, 2.0, 0.25); clip_observations 100
#   joints     the simulator's DOF order for a1.urdf / go1.urdf: FL, FR, RL, RR, each hip, thigh, calf
#   defaults   A1RoughCfg.init_state.default_joint_angles (Go1 configs use the same): hip +0.1 on the left legs,
#              -0.1 on the right, thigh 0.8 front / 1.0 rear, calf -1.5
# A real Go1's log lists its joints FR, FL, RR, RL (unitree_legged_sdk order): the joint blocks pick them by name.
format: travdata.critic_input_spec
format_version: 1
name: legged_gym-go1
description: >-
  legged_gym Go1/A1 flat-terrain observation, 48 values: base linear velocity x2 (vx, vy from odometry, vz 0) |
  angular velocity x0.25 | projected gravity | commands x(2, 2, 0.25) | joint positions - default |
  joint velocities x0.05 | last actions; joints in legged_gym's order FL, FR, RL, RR; clipped to +-100.
blocks:
  # base linear velocity in the body frame: odometry gives vx, vy; vz is not measured (about 0 on the ground)
  - feature: observation.velocity
    select: [0, 1]
    scale: [2.0]
    clip: 100.0
  - constant: [0.0]
  - feature: observation.imu.angular_velocity
    size: 3
    scale: [0.25]
    clip: 100.0
  - feature: observation.imu.orientation
    transform: projected_gravity
    clip: 100.0
  # the commanded (vx, vy, yaw rate), /cmd_vel
  - feature: action
    select: [0, 1, 2]
    scale: [2.0, 2.0, 0.25]
    clip: 100.0
  - feature: observation.joints.position
    select: [FL_hip_joint, FL_thigh_joint, FL_calf_joint, FR_hip_joint, FR_thigh_joint, FR_calf_joint,
             RL_hip_joint, RL_thigh_joint, RL_calf_joint, RR_hip_joint, RR_thigh_joint, RR_calf_joint]
    offset: [-0.1, -0.8, 1.5, 0.1, -0.8, 1.5, -0.1, -1.0, 1.5, 0.1, -1.0, 1.5]
    clip: 100.0
  - feature: observation.joints.velocity
    select: [FL_hip_joint, FL_thigh_joint, FL_calf_joint, FR_hip_joint, FR_thigh_joint, FR_calf_joint,
             RL_hip_joint, RL_thigh_joint, RL_calf_joint, RR_hip_joint, RR_thigh_joint, RR_calf_joint]
    scale: [0.05]
    clip: 100.0
  # the policy's previous output (policy units: joint target = 0.25 * action + default). From a JointState the
  # joints are picked by name; a Float32MultiArray has no joint names (the converter calls its components
  # action_0, action_1, ...) and is the policy's own vector, already in legged_gym's order (unnamed: in_order).
  # A log with only joint targets can use instead:
  #   feature: locomotion.joint_targets, select: <the names above>, offset: <the offsets above>, scale: [4.0]
  - feature: locomotion.last_action
    select: [FL_hip_joint, FL_thigh_joint, FL_calf_joint, FR_hip_joint, FR_thigh_joint, FR_calf_joint,
             RL_hip_joint, RL_thigh_joint, RL_calf_joint, RR_hip_joint, RR_thigh_joint, RR_calf_joint]
    unnamed: in_order
    clip: 100.0
