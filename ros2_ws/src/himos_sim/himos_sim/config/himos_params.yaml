# HIMoS parameters: the one source of truth for the batch runner and every ROS 2 node.
# Values are from Tab. I of the paper unless a comment says "chosen"; a chosen value names why.
# Units: m, s, rad unless the key says otherwise (fov_deg).

world:
  resolution: 0.25        # m per cell (Sec. VI-A); the planners assume this value

vehicle:
  dt: 0.5                 # s, planning and sensing step (Tab. I: 2 Hz)
  v_max: 0.5              # m/s, bound on the planar speed |(v_x, v_y)| (Tab. I)
  omega_max: 1.0          # rad/s, bound on |omega| (Tab. I)

sensors:
  fls:                    # forward-looking sonar, observes substrate s
    range: 6.0            # R [m]
    fov_deg: 90.0         # full angular span
    error_slope: 0.1      # P_TP = 1 - 0.1 d/R, P_FP = 0.1 d/R
  flc:                    # forward-looking camera, observes coral targets c
    range: 2.5
    fov_deg: 60.0
    error_slope: 0.15     # P_TP = 1 - 0.15 d/R, P_FP = 0.15 d/R
  dlc:                    # down-looking camera, noise-free (Eq. 2)
    side: 1.0             # square footprint side L_DLC [m], aligned with the heading

belief:
  prior: 0.5              # P(s=1) and P(c=1 | s=1) before any observation (Sec. II-B)
  # chosen: |l| <= 6.9 is p in [0.001, 0.999]; one near-range FLS hit is worth ~6 in log-odds, so a
  # tighter bound would make a single observation final, a looser one keeps p=1 unreachable anyway.
  l_min: -6.9
  l_max: 6.9
