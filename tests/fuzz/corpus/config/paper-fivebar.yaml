# The paper's parallel five-bar study (Section 4.2, Table 2) on the in-process
# plant: the A -> B -> C path, passed through B without stopping, mechanism in
# a vertical plane, elbows out (docs/fivebar.md). Meant to match
# `aslpd reproduce parallel` (its defaults: 8 kHz, 9 iterations).
format_version: 1

backend:
  kind: in-process
  plant: fivebar
  substeps: 1

joints:
  - name: left_base          # phi1, at O1
    max_torque_Nm: 2000      # far above the run's ~20 N m peak: never binds
  - name: right_base         # phi4, at O2
    max_torque_Nm: 2000

controller:
  kp0_Nm_per_rad: [20, 20]   # Kp^0 = diag(20, 20)
  kd0_Nm_s_per_rad: [12, 12] # Kd^0 = diag(12, 12)
  schedule:
    kind: paper              # beta(j) = 2 j
  limits:
    - { max_abs_error_rad: 1.5, max_abs_velocity_rad_s: 50.0 }
    - { max_abs_error_rad: 1.5, max_abs_velocity_rad_s: 50.0 }

task:
  reference:
    kind: fivebar-abc        # 0.5 s, septic path, joint references by IK
  rate_hz: 8000
  iterations: 9

logging:
  out_dir: out/paper-fivebar
  trace_iterations: [2, 5, 8]  # Fig. 8's torques
