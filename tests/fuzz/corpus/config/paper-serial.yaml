# The paper's serial-arm study (Ouyang, Zhang & Gupta 2006, Section 4.1,
# Table 1) on the in-process plant. `aslpd run examples/paper-serial.yaml`
# prints and writes the same per-iteration numbers as `aslpd reproduce serial`
# (tests/config checks the two iterations.csv files are equal).
# Every key, its unit and range: docs/config.md.
format_version: 1

backend:
  kind: in-process
  plant: serial-arm          # D(q) q'' + C q' + G + d(t) = T, vertical plane
  disturbance_scale: 1.0     # a in d1 = a 0.3 sin t, d2 = a 0.1 (1 - e^-t)
  substeps: 1                # RK4 steps per tick, torque held over the tick
  actuation_delay_ticks: 0   # 1 models synchronous CANopen

joints:
  - name: shoulder
    max_torque_Nm: 2000      # far above the run's ~100 N m peak: never binds
  - name: elbow
    max_torque_Nm: 2000

controller:
  kp0_Nm_per_rad: [20, 10]   # Kp^0 = diag(20, 10)
  kd0_Nm_s_per_rad: [20, 10] # Kd^0 = diag(20, 10)
  schedule:
    kind: paper              # beta(0) = 1, beta(j) = 2 j
  feedforward: true
  # Guards for a simulated arm: outside the paper's run (|e| < 1.7 rad,
  # |q'| < 5 rad/s), tight enough to stop a diverging run early.
  limits:
    - { max_abs_error_rad: 3.0, max_abs_velocity_rad_s: 50.0 }
    - { max_abs_error_rad: 3.0, max_abs_velocity_rad_s: 50.0 }

task:
  reference:
    kind: paper-serial       # q_d = (sin 3t, cos 3t) on [0, 5] s
  rate_hz: 4000              # 4 -> 8 kHz moves no Table 1 cell by 1 %
  iterations: 9              # 0 .. 8, the columns of Table 1

logging:
  out_dir: out/paper-serial
  trace_iterations: [0, 6, 8]  # the data of Figs. 2 and 3

# Opt-in persistence of the learned torque profile (resumes where it left off):
# profile:
#   path: out/paper-serial/serial.profile
#   ramp_in_s: 0.5
