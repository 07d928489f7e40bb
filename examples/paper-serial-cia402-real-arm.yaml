# The paper's serial-arm study (Section 4.1) on a REAL arm in gravity: two CiA 402
# drives in cyclic synchronous torque mode, one per joint, over CANopen at 1 kHz.
# Unlike paper-serial-cia402.yaml nothing here needs the virtual drives' simulation
# reset (object 0x2F00, never sent): every iteration
#   - starts at rest: a 1 s run-up from rest joins the sinusoid (q_d(0) = (-1.275, 0.1)
#     rad), a 1 s run-out brings it back to rest; the 7 s task is learned as a whole;
#   - is preceded by a return move: from where the run-out left the arm to the task's
#     start, with a bounded velocity and acceleration, PD + the arm's gravity G(q), then a
#     wait until it has settled (fault, exit 3, when it does not within timeout_s);
# the drives' power stage comes on holding the arm (holding torque preloaded into 0x6071
# before "enable operation"), the holding brakes are released only after that and
# applied before the power stage goes off (0x60FE, under the master's control).
# Rehearse it against the virtual drives, which render the brakes and the arm:
#   aslpd plant --iface vcan0 --protocol cia402 --nodes 1,2 &
#   aslpd run examples/paper-serial-cia402-real-arm.yaml
# writes the same iterations.csv as
#   aslpd reproduce serial --backend cia402 --iface vcan0 --rate-hz 1000 \
#       --run-up 1 --run-out 1 --return-move
# (tests/hil/test_hil_run_config.cpp checks it, and that no 0x2F00 SDO is on the bus).
#
# BEFORE A REAL ARM (marked "real drive:" below): the scales, limits and gravity model
# are the paper's arm on 200 N m direct drives; put in yours. The watchdogs are generous
# for the software-emulated test VM; tighten them. The gravity model is the serial arm's
# nominal G(q) (tools/aslpd/serial_arm_gravity.hpp): an arm with other masses needs its
# own, or gravity_compensation: false (then iteration 0's move has no hold torque and may
# time out, by design). Safe Torque Off is the drive hardware's job (STO input, e-stop
# chain), not this file's. Every key: docs/config.md.
format_version: 1

backend:
  kind: cia402
  bus:
    interface: vcan0            # real drive: can0 (ip link set can0 up type can bitrate 1000000)
    bitrate_bit_s: 1000000
    max_load: 0.6               # share of the bus the cyclic frames may take
    pdo_layout: statusword-event  # 595 bits per cycle for two drives (the brake bit in RPDO1): 59.7 % at 1 kHz
    master_node_id: 127         # our heartbeat: 0x77F
    master_heartbeat_period_s: 0.1
    master_heartbeat_timeout_s: 3.0  # real drive: 0.3 (3 missed heartbeats)
    drive_heartbeat_period_s: 0.1
    # A drive stops by itself when no RPDO arrives this long. Real drive: 0.1 (100
    # cycles); it must stay above every brake time below (no RPDO is sent while the
    # master waits for a brake; the loader checks it).
    rpdo_timeout_s: 2.0
    tpdo_timeout_s: 1.0         # real drive: 0.05; must be < rpdo_timeout_s
    safe_stop_confirm_s: 0.2
    # The rehearsal runs against SYNC-locked virtual drives (`aslpd plant --protocol cia402`):
    # lockstep, no TPDO window, no held cycle between iterations. REAL DRIVE: delete this
    # line; the master then wants each SYNC's TPDOs within tpdo_window_s (default half the
    # period) and keeps SYNC + holding RPDOs going between iterations.
    lockstep: true

joints:
  - name: shoulder
    node_id: 1
    encoder_counts_per_rev: 1048576     # real drive: your encoder (0x608F), 2^20 here
    velocity_units_per_rev_s: 1048576   # 0x606C in increments/s (rpm would be 60)
    gear_ratio: 1                       # real drive: motor turns per joint turn
    sign: 1
    offset_rad: 0.0                     # real drive: the joint angle at encoder zero (0 = horizontal)
    motor_rated_torque_Nm: 200          # 0x6076: 0x6071 steps of 0.2 N m
    # 0x6072, joint side: 3x rated. The run peaks at ~165 N m (iteration 8), holding the
    # arm horizontal takes 110 N m; the return move is bounded below it (max_torque_Nm).
    max_torque_Nm: 600
    max_velocity_rad_s: 8               # 0x6080; the run peaks at 3.3 rad/s (iteration 0)
    sdo_timeout_s: 1.0                  # per attempt; short ones fail bring-up
    sdo_retries: 2
    boot_timeout_s: 5.0
    heartbeat_timeout_s: 3.0            # real drive: 0.3
    state_timeout_s: 1.0
    safe_stop: quick-stop               # never zero torque: the arm is in gravity
    quick_stop_option: 2                # 0x605A; real drive: one that holds, then brakes (docs/cia402.md)
    abort_connection_option: 1          # 0x6007: fault when the master goes silent
    # The holding brake under the master's control (0x60FE): released after "operation
    # enabled" with the holding torque in force, applied before the power stage goes off.
    # Real drive: the brake's release / engage times from its datasheet (20-200 ms).
    brake: { control: true, release_s: 0.08, apply_s: 0.04 }
  - name: elbow
    node_id: 2
    encoder_counts_per_rev: 1048576
    velocity_units_per_rev_s: 1048576
    gear_ratio: 1
    sign: 1
    offset_rad: 0.0
    motor_rated_torque_Nm: 200
    max_torque_Nm: 600
    max_velocity_rad_s: 8
    sdo_timeout_s: 1.0
    sdo_retries: 2
    boot_timeout_s: 5.0
    heartbeat_timeout_s: 3.0
    state_timeout_s: 1.0
    safe_stop: quick-stop
    quick_stop_option: 2
    abort_connection_option: 1
    brake: { control: true, release_s: 0.08, apply_s: 0.04 }

controller:
  kp0_Nm_per_rad: [20, 10]   # Kp^0 = diag(20, 10)
  kd0_Nm_s_per_rad: [20, 10] # Kd^0 = diag(20, 10)
  schedule:
    kind: paper              # beta(0) = 1, beta(j) = 2 j
    # A real arm's beta is bounded (docs/robust-learning.md, "On hardware"): the loader
    # refuses the paper's unbounded 2 j here. The gain bound at 1 kHz with the drives' one
    # tick of delay is 14.6 at safety 0.5 (stability limit 29.3): 14 stays below it, so
    # iterations 0..7 are the paper's and iteration 8 learns at 14 instead of 16. Real
    # drive: the bound of your arm, or controller.robust (gain_bound: cap) to cap there
    # automatically from the inertia model.
    cap: 14
  # Guards (abort through the safe stop, exit 3); the position bounds are the drives' too.
  # Iteration 0 (PD alone) lags by up to 1.6 rad and reaches q1 = -2.3 rad; later ones
  # stay within [-1.28, 1.0] x [-1.03, 1.0] rad. Real drive: your arm's travel.
  limits:
    - { max_abs_error_rad: 2.0, max_abs_velocity_rad_s: 6.0, min_position_rad: -2.8, max_position_rad: 1.5 }
    - { max_abs_error_rad: 2.0, max_abs_velocity_rad_s: 6.0, min_position_rad: -1.5, max_position_rad: 1.5 }

task:
  reference:
    kind: paper-serial       # q_d = (sin 3t, cos 3t) on [0, 5] s, between run-up and run-out
  rate_hz: 1000              # two drives on 1 Mbit/s: 1.16 kHz at most at max_load 0.6
  iterations: 9
  # Real drive: paced (SYNC on absolute deadlines, the 0x1006 period the drives expect).
  # The virtual drives step per SYNC, so pacing changes no number.
  pacing: paced
  run_up_s: 1.0              # from rest at (-1.275, 0.1) rad into the sinusoid
  run_out_s: 1.0             # from the sinusoid to rest at (-0.904, -0.905) rad
  # The arm's gravity, required on a real arm: the preload before enable, the safe stop's
  # holding torque and the return move all use it. Real drive: yours, or none (zero).
  gravity_model: serial-arm-paper
  between_iterations:
    mode: return-move        # never `reset` on real drives (0x2F00 is the virtual drives')
    gravity_compensation: true     # T = G(q) + Kp (q_r - q) + Kd (q_r' - q')
    max_velocity_rad_s: 1.0        # the move's reference, every joint
    max_acceleration_rad_s2: 4.0
    position_tolerance_rad: 0.002  # settled: within this of the start ...
    velocity_tolerance_rad_s: 0.01 # ... below this speed ...
    settle_s: 0.2                  # ... for this long
    timeout_s: 15                  # not settled by then: fault, safe stop, exit 3
    max_error_rad: 0.5             # |q_r - q| beyond this while moving: the arm does not follow
    kp_Nm_per_rad: [400, 200]      # stiffer than Kp^0: holds against the disturbance
    kd_Nm_s_per_rad: [80, 40]
    max_torque_Nm: [500, 500]      # each <= joints[i].max_torque_Nm

logging:
  out_dir: out/paper-serial-cia402-real-arm

# Keep what was learned across runs (a real arm should not start from PD every time):
# profile:
#   path: out/paper-serial-cia402-real-arm/serial.profile
#   ramp_in_s: 0.5

# Real drive: the loop thread's real-time set-up (docs/timing.md, "The production loop").
# On a real interface (one with a bus device: /sys/class/net/can0/device) `strict` refuses
# the run (exit 6) when a step is denied; over vcan a denial is printed and the run goes on.
# An iteration with an overrun is not learned from there (task.max_overruns, default 0).
# realtime:
#   priority: 80
#   cpu: 1
#   lock_memory: true
#   dma_latency_us: 0
#   strict: true
