# The paper's serial-arm study (Section 4.1) on two CiA 402 drives in cyclic
# synchronous torque mode, one per joint, over CANopen at 1 kHz. Against the
# virtual drives:
#   aslpd plant --iface vcan0 --protocol cia402 --nodes 1,2 &
#   aslpd run examples/paper-serial-cia402.yaml
# writes the same iterations.csv as
#   aslpd reproduce serial --backend cia402 --iface vcan0 --rate-hz 1000
# (tests/hil/test_hil_run_config.cpp checks it). The drive settings are those of
# `reproduce serial --backend cia402` (tools/aslpd serial_study.cpp,
# paper_cia402_config()); the watchdogs are generous for the software-emulated
# test VM: real drives want them tighter. Every key: docs/config.md.
#
# Synchronous PDOs: a torque written after SYNC k acts from SYNC k+1, so the
# loop has one period of actuation delay (1 kHz: iteration 8 is ~17 % worse
# than the paper's continuous-time figures; docs/cia402.md has the table).
format_version: 1

backend:
  kind: cia402
  # These are the virtual drives: between iterations the arm is put back by their
  # simulation-reset object 0x2F00 (task.between_iterations.mode: reset, the default),
  # which a real drive does not have. For a real arm: paper-serial-cia402-real-arm.yaml.
  virtual_drives: true
  bus:
    interface: vcan0
    bitrate_bit_s: 1000000
    max_load: 0.6               # share of the bus the cyclic frames may take
    # Position + velocity in one TPDO, statusword on change: 515 bits per cycle
    # for two drives (51.5 % at 1 kHz); statusword-cyclic needs 665 (refused here).
    pdo_layout: statusword-event
    master_node_id: 127         # our heartbeat: 0x77F
    master_heartbeat_period_s: 0.1
    master_heartbeat_timeout_s: 3.0  # the drives fault when our heartbeat stops this long
    drive_heartbeat_period_s: 0.1
    rpdo_timeout_s: 2.0         # a drive stops by itself when no RPDO arrives this long
    tpdo_timeout_s: 1.0         # we wait this long for a SYNC's TPDOs (< rpdo_timeout_s)
    safe_stop_confirm_s: 0.2

joints:
  - name: shoulder
    node_id: 1
    encoder_counts_per_rev: 1048576     # 2^20 increments per motor revolution (0x6064)
    velocity_units_per_rev_s: 1048576   # 0x606C in increments/s (rpm would be 60)
    gear_ratio: 1                       # motor revolutions per joint revolution
    sign: 1
    offset_rad: 0.0
    motor_rated_torque_Nm: 200          # 0x6076: 0x6071 steps of 0.2 N m
    max_torque_Nm: 1000                 # 0x6072; far above the run's ~100 N m peak
    max_velocity_rad_s: 50              # 0x6080
    sdo_timeout_s: 1.0                  # per attempt; short ones fail bring-up
    sdo_retries: 2
    boot_timeout_s: 5.0
    heartbeat_timeout_s: 3.0            # the drive's heartbeat, as we consume it
    state_timeout_s: 1.0                # per power-state transition
    safe_stop: quick-stop               # never zero torque: the arm is in gravity
    quick_stop_option: 2                # 0x605A: quick-stop ramp, then switch on disabled
    abort_connection_option: 1          # 0x6007: fault when the master goes silent
  - name: elbow
    node_id: 2
    encoder_counts_per_rev: 1048576
    velocity_units_per_rev_s: 1048576
    gear_ratio: 1
    sign: 1
    offset_rad: 0.0
    motor_rated_torque_Nm: 200
    max_torque_Nm: 1000
    max_velocity_rad_s: 50
    sdo_timeout_s: 1.0
    sdo_retries: 2
    boot_timeout_s: 5.0
    heartbeat_timeout_s: 3.0
    state_timeout_s: 1.0
    safe_stop: quick-stop
    quick_stop_option: 2
    abort_connection_option: 1

controller:
  kp0_Nm_per_rad: [20, 10]   # Kp^0 = diag(20, 10)
  kd0_Nm_s_per_rad: [20, 10] # Kd^0 = diag(20, 10)
  schedule:
    kind: paper              # beta(0) = 1, beta(j) = 2 j
  # Guards outside the paper's run; the position bounds are the drives' too.
  limits:
    - { max_abs_error_rad: 3.0, max_abs_velocity_rad_s: 50.0, min_position_rad: -50.0, max_position_rad: 50.0 }
    - { max_abs_error_rad: 3.0, max_abs_velocity_rad_s: 50.0, min_position_rad: -50.0, max_position_rad: 50.0 }

task:
  reference:
    kind: paper-serial       # q_d = (sin 3t, cos 3t) on [0, 5] s
  rate_hz: 1000              # two drives on 1 Mbit/s: 1.16 kHz at most at max_load 0.6
  iterations: 9

logging:
  out_dir: out/paper-serial-cia402
