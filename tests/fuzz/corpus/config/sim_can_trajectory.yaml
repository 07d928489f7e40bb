format_version: 1
backend:
  kind: sim-can
  plant: serial-arm
  bus:
    interface: vcan0
joints:
  - name: a
    node_id: 1
    max_torque_Nm: 200
  - name: b
    node_id: 2
    max_torque_Nm: 200
controller:
  kp0_Nm_per_rad: [20, 10]
  kd0_Nm_s_per_rad: [20, 10]
  schedule:
    kind: paper
task:
  reference:
    kind: trajectory-file
    file: traj.csv
  rate_hz: 1000
  iterations: 2
profile:
  path: out/x.profile
  ramp_in_s: 0.001
