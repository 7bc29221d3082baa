# Robustness set (one case of ../../sweeps/robustness.yaml, which runs them all: python cosim/sweep.py
# cosim/sweeps/robustness.yaml): the main job (../paper_controlled_multibody.yaml: +6.5 kg unknown to the controller
# ramped in over 30 s, eq. (25) waves from t = 40 s ramped in over 5 s, metric windows 70-170 s, configuration
# mechanism) with ONE change, the fields below. Animation off (keeps the run short). The controller FMU's gains are the
# committed design (fmu/design/gains.json, designed at the default parameters): a plant change here is unknown to the
# controller.
#
# Varies: Gaussian measurement noise on the controller's inputs (realism.noise, fixed seed). Reported, not pass/fail.
# The standard deviations, from typical data sheets:
#  - top pose from the leg lengths through forward kinematics: a linear actuator's position sensor (an incremental
#    encoder or a magnetostrictive sensor of 1 um resolution, repeatability a few um) taken as sigma_l = 5 um per leg.
#    At home, J_T^-1 (model/kinematics.py top_jacobian) maps independent leg errors to 1.33, 1.33, 0.46 x sigma_l
#    in x, y, z and 5.4, 5.4, 7.5 rad/m x sigma_l about x, y, z: top position 6e-6 m (the RMS over the axes x 5 um,
#    rounded up), top rotation 3e-5 rad (the RMS over the axes, 6.2 rad/m x 5 um).
#  - top velocity: differences of that position over T = 10 ms, sqrt(2) x 6e-6 m / 0.01 s = 8.5e-4 m/s (the
#    schema draws it independently of the position noise; the differenced noise is in fact correlated with it).
#  - top angular velocity: a MEMS IMU gyro on the top, noise density 0.014 deg/s/sqrt(Hz) (Bosch BMI088 class)
#    times sqrt(50 Hz) (the Nyquist band of the 100 Hz controller): 0.099 deg/s = 1.7e-3 rad/s.
#  - base rotation: a ship's motion reference unit, roll/pitch accuracy 0.02 deg RMS (mid-grade units; top-grade
#    MRUs quote 0.008 deg): 3.5e-4 rad.
#  - base position: enters only the Jacobian through the top-base geometry (the translation error uses the top's
#    world position). A ship MRU's real-time heave (5 cm or 5 %) is meaningless at this scale; taken as 1e-4 m,
#    the level of a lab motion simulator's own pose estimate.
#  - the deck's velocity and acceleration (the feed-forwards' and the frequency estimator's inputs), a ship's motion
#    reference unit of the Kongsberg Seatex MRU 5 class (Kongsberg Seatex, "5th Generation MRU Products", product
#    table of 30 Jan 2013, https://www.scribd.com/document/495093435/1-MRU-5th-gen-PHF: MRU 5 roll/pitch 0.02 deg,
#    heave 5 cm, acceleration 0.01 m/s^2): base acceleration 0.01 m/s^2 (that table's figure). Its angular rate comes
#    from MEMS gyros; the table gives no rate figure, so a MEMS IMU's gyro noise density 0.007 deg/s/sqrt(Hz) (Xsens
#    MTi-1 data sheet, gyroscope block) times sqrt(50 Hz, the controller's Nyquist band): 8.6e-4 rad/s. Angular
#    acceleration: that rate differenced over T = 10 ms, sqrt(2) x 8.6e-4 / 0.01 = 0.12 rad/s^2. Velocity: no
#    data-sheet figure either (an MRU integrates its accelerometers); taken as the acceleration accuracy over a 1 s
#    integration, 0.01 m/s (an assumption).
extends: ../paper_controlled_multibody.yaml
description: "Robustness (reported): measurement noise on the controller's inputs (data-sheet levels, seed 20251)"
realism:
  noise:
    seed: 20251
    top_position_m: 6.0e-06
    top_rotation_rad: 3.0e-05
    top_velocity_m_s: 0.00085
    top_angular_velocity_rad_s: 0.0017
    base_position_m: 0.0001
    base_rotation_rad: 0.00035
    base_velocity_m_s: 0.01
    base_angular_velocity_rad_s: 0.00086
    base_acceleration_m_s2: 0.01
    base_angular_acceleration_rad_s2: 0.12
outputs:
  animation: false
