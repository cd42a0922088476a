# hrc_viz configuration. Units: metres, seconds, radians. World frame: table
# top at z = table_height, the worker at the bottom left of the xy-plane, the
# robot at the top right. A file given with `--config FILE` is laid over this
# one, so it may hold only the keys it changes (a list is replaced whole).

workcell:
  table_height: 0.0              # m
  start_area:                    # where the worker picks up rings; leaving it is motion onset
    center: [-0.30, -0.25, 0.08] # m
    size: [0.16, 0.16, 0.16]     # m (full edge lengths)
  goal_area:                     # low box over the casting model; entering it is motion cessation
    center: [0.165, 0.195, 0.05] # m
    size: [0.23, 0.23, 0.10]     # m
  slots:                         # the casting model's four slots; neighbours in this list are adjacent
    - {name: slot_1, position: [0.090, 0.270, 0.03]}   # m
    - {name: slot_2, position: [0.140, 0.220, 0.03]}   # m
    - {name: slot_3, position: [0.190, 0.170, 0.03]}   # m
    - {name: slot_4, position: [0.240, 0.120, 0.03]}   # m
  robot_base:
    position: [0.55, 0.50, 0.0]  # m
    yaw: -2.44                   # rad about world z (faces the casting model)
  loading_area:                  # where the robot picks up rings
    center: [0.60, 0.05, 0.05]   # m
    size: [0.12, 0.12, 0.10]     # m

robot:                           # the simulated Franka Panda (example-robot-data URDF, pinocchio), section 4.4
  tcp_offset: 0.1034             # m, TCP along the hand's z axis: between the fingertips
  q_rest: [0.0, -0.785, 0.0, -2.356, 0.0, 1.571, 0.785]  # rad, posture the IK's null space pulls towards
  joint_limit_margin: 0.05       # rad, kept from every joint limit by the IK
  taught_duration: 2.5           # s, duration of each taught pick-to-slot demonstration
  approach_height: 0.05          # m, above the slot (and the pick point) where a taught motion ends (starts)
  lift: 0.12                     # m, how far the taught motion rises mid-way
  display_mesh_cell: 0.006       # m, the browser's robot meshes merge vertices within cubes this size (0: full 135 k triangles)
  approach_from: 0.20            # m, the taught path comes to a slot from this far behind it (the robot's side of the row)
  ik:                            # damped least squares, one call per 1 kHz control step
    max_iterations: 3            # Newton steps per control step (warm-started; one is usually enough)
    tolerance: 1.0e-5            # m and rad, stop iterating below this pose error
    damping: 0.05                # 1, largest damping lambda, reached at zero manipulability
    manipulability_threshold: 0.03  # 1, damping starts below this sqrt(det(J J^T))
    null_space_gain: 0.5         # 1/s, pull of the redundant joint towards q_rest
    velocity_scale: 1.0          # 1, share of the URDF's joint velocity limits a step may use
  franky:                        # a real or simulated Franka: python app.py --robot franky://HOST
    joint_stiffness: [600.0, 600.0, 600.0, 600.0, 250.0, 150.0, 50.0]  # Nm/rad, joint impedance tracking the IK's joints (libfranka's example gains)
    start_speed: 0.1             # 1, share of the robot's velocity / acceleration / jerk limits for the move to the start pose
    reach_tolerance: 0.005       # m, IK error above which a target is out of reach: error and stop
    connect_timeout: 3.0         # s, wait for the robot's FCI port before giving up
    state_timeout: 2.0           # s, no new robot state for this long: connection lost, stop (a backstop: a real robot stops itself within ms of lost packets)
    hold_after: 0.01             # s of robot time with no new target: the watchdog holds the last one at rest (the tracker would keep its velocity, and the arm run on)
    speed_stop: 1.0              # 1, a joint faster than this share of its speed limit (FR3: 2.62 rad/s for joints 1-4) stops the robot (a real FR3's reflex does at its limits; franky-sim has none)
    lead: 0.05                   # s, targets are queued this far ahead of the arm: the loop's work between hand samples (the model, a camera's tracker, the page) runs while the arm moves; the arm follows this much later

supervisor:                      # the loop of Figure 2 (hrc_viz/supervisor.py)
  prediction_confidence: 0.5     # 1, a new predicted slot needs at least this probability ... (also a slider in the web app's Model panel)
  prediction_hold_samples: 2     # samples, ... for this many hand samples in a row before the robot reacts
  pick_time: 0.5                 # s, the robot picks a part at its loading area
  place_time: 0.5                # s, the robot places a part in a slot
  arrive_tolerance: 0.005        # m, the robot has arrived within this distance of its DMP goal ...
  arrive_speed: 0.02             # m/s, ... moving slower than this
  policy: paper                  # the robot's slot policy: paper (same/adjacent slot -> farthest free, else retreat),
                                 # time (nearest safe slot, hover instead of retreat), confidence (uses the whole p(slot)),
                                 # anticipate (confidence, with the worker's next slot learnt from the order of their placements)
  slot_separation: 0.05          # m, time and confidence: a slot nearer than this to the worker's is unsafe (0.05: its own only)
  lost_tracking:                 # fail-safe when the hand is not seen (e.g. the robot hides it from the camera)
    slow_after: 0.3              # s, hand missing this long: k_tau at most safe_speed
    stop_after: 1.0              # s, hand missing this long: the robot stops
    safe_speed: 0.3              # 1, k_tau cap while slowed
    resume_time: 0.5             # s, once the hand is back the cap rises from 0 to 1 over this time (smooth restart)
  resume_after_hold: 0.3         # s, after the robot held a late loop's target at rest (robot.franky.hold_after), k_tau is 0 until the arm rests there (arrive_tolerance, arrive_speed), then its cap rises from 0 to 1 over this time
  speed_up_time: 0.2             # s, k_tau rises from 0 to 1 over at least this time, whatever its cause (a hand that leaves at once, a dragged one: the DMP's speed would step from 0 to full in one control step); it falls at once. 0: no limit (the paper's)
  worker:                        # the replayed worker (dataset replay, collaboration benchmark)
    place_time: 0.5              # s, the hand rests at the slot after a reach
    return_time: 1.2             # s, from the slot back to the start area
    approach_time: 0.3           # s, within the start area to the next recording's first sample
    patience: 5.0                # s, a worker held mid-reach by the robot at their slot (costly conflicts) waits at most this long per reach, then reaches on

dmp:                             # third-order Cartesian DMPs, eqs. 2-9; D = 2 sqrt(K), H = sqrt(K)
  K_p: 100.0                     # 1 (stiffness in phase-normalised time, position)
  K_o: 100.0                     # 1 (stiffness in phase-normalised time, orientation)
  alpha_x: 4.0                   # 1, phase decay: x(tau) = exp(-alpha_x)
  n_basis: 30                    # count of radial basis functions per dimension
  basis_width: 1.0               # 1, std of each basis in phase / spacing of centres
  ridge: 1.0e-8                  # 1, least-squares regularisation of the weight fit
  switch_min_progress: 0.1       # 1 (1 - x); switches earlier than this are regularised (see dmp/switching.py)

safety:                          # speed scaling near the hand, section 3.4
  mode: paper                    # paper (k_tau minimum-jerk ramp) | iso_ts_15066 (speed and separation monitoring)
  d_s: 0.30                      # m, full speed at and beyond this hand-TCP distance
  d_u: 0.05                      # m, stop below this distance
  delta: 1.0e-8                  # m, k_tau = epsilon = k_tau(d_u + delta) below d_u + delta
  iso_ts_15066:                  # illustrative defaults: take real values from the cell's risk assessment
    v_h: 1.6                     # m/s, human approach speed (ISO 13855)
    T_r: 0.1                     # s, robot reaction time
    T_s: 0.25                    # s, robot stopping time
    C: 0.0                       # m, intrusion distance
    Z_d: 0.02                    # m, position uncertainty of the hand sensing
    Z_r: 0.005                   # m, position uncertainty of the robot

onset:                           # motion onset / cessation, section 3.2.1
  debounce_samples: 2            # samples in a row needed to change state (rejects one-frame jitter)
  pre_samples: 3                 # samples, kept before onset
  post_samples: 3                # samples, kept after cessation
  rest_lookback: 3.0             # s before onset searched for where the hand last rested: the segment (what the intention model is given) begins pre_samples before it moved from there, as trained reaches begin (0: pre_samples before onset, the paper's; README, Onset and cessation)

camera:
  rate_hz: 30.0                  # Hz, hand samples

control:
  rate_hz: 1000.0                # Hz, robot control (DMP integration)

intent:
  model_path: models/lstm.pt     # path relative to the project root; the app's default model
  normalisation: auto            # input representation: auto (training picks velocity or start-velocity-world from held-out people; without them start-velocity-world, unless world end points are clearly better on the random share; README, Where a person works) | world (standardised world xyz) | start (displacement from the reach's first sample) | both (6 channels) | velocity (world xyz and velocity, 6 channels) | start-velocity (displacement and velocity) | start-velocity-world (those and world xyz, 9 channels) | goals (velocity and the distance to each class's end point, 6 + m channels); the shipped models use world
  prep_mode: centred             # preprocessing windows: centred (paper, W = 16 samples look-ahead 15) | causal (look back only)
  tf_attention: full             # transformer attention within a prefix: full (paper) | causal (masked, one pass gives every prefix)
  rule_probabilities: true       # a fitted baseline as the app's model (python -m hrc_viz.intent train --arch end-point ...), and as evaluate, compare and loso tell it to the filter: true gives p, the softmax of its scores at the scale fit on its training file, across its people (surer the farther the hand has come), so prediction_confidence and the worker's habits weigh it as a network's: in the collaboration benchmark fewer conflicts after onset in every rule cell than the same rule always sure (README, Rules with probabilities); false: always sure of the slot it names
  adapt:                         # online adaptation to the worker at hand: the LSTM's output layer, or a fitted rule's end points, learns from each finished reach
    enabled: false               # also a checkbox in the web app's Model panel
    steps: 5                     # preconditioned gradient steps per finished reach
    lr: 1.0                      # 1, step size (1: a Newton-like step of recursive least squares' scale)
    l2: 0.1                      # 1, pull of the adapted layer towards the trained one (and RLS's prior)
    rule_prior: 0.5              # reaches, a fitted rule's trained end point of a slot weighs as much as this many of the worker's reaches of it (nearest-neighbour takes the reaches as curves); so does the LSTM end-point prior's
    prior_end_points: true       # an LSTM with the end-point prior: its end points adapt as the end-point rule's do, beside the output layer
  model:                         # networks that new training builds (checkpoints carry their own sizes)
    d_model: 256                 # units, width of the features and of every LSTM / transformer layer (paper)
    lstm_layers: 3               # layers, stacked LSTM layers (paper)
    dropout: 0.0                 # 1, share of the LSTM's features dropped while training (between layers and before the output layer; 0: none, as in the paper)
    end_point_prior: true        # the LSTM's logits start from the end-point rule's and learn what to add (velocity or goals inputs; README, End-point prior)
    heading_prior: false         # and from the heading rule's: which way the hand set off (start-velocity inputs only; README, Heading)
    minimum_jerk_prior: false    # the end-point rule looks to where a minimum-jerk reach would stop, not 0.1 s ahead (README, Minimum-jerk end point)
  train:                         # section 4.1.2
    lr: 1.0e-3                   # 1, Adam learning rate (paper)
    lr_transformer: 3.0e-4       # 1, Adam learning rate of transformer / transformer-noprep (at 1e-3 it stayed at chance; README)
    batch_size: 40               # trajectories per step
    max_epochs: 1000             # epochs, upper bound
    patience: 100                # epochs without validation improvement before stopping (paper: 100)
    gamma_alpha: 5.0             # 1, alpha of gamma_n = 1 / (1 + exp(-alpha (n-1)/(L-1) + 0.5)); the seed gives no value
    prefixes_per_trajectory: 8   # prefixes sampled per trajectory and step where one pass cannot give them all (0: all)
    val_fraction: 0.2            # 1, share of TRAIN held out for early stopping when no --val is given
    val_by: subject              # how that share is drawn: subject (whole people; random below 3 subjects) or random (per label); README: Early stopping on held-out people
    workplace_shift: 0.0         # m, half-width of a random x, y offset given to the world positions of start-velocity-world inputs, per trajectory and epoch (0: none; README, How far away the new person works)
    time_warp: 1.0               # 1, largest factor by which each training reach is replayed slower or faster, drawn log-uniform in [1/w, w] per trajectory and epoch (1: none; README, How fast the new person moves)
    residual_l2: 0.0             # 1, weight of a penalty on what the network adds to the end-point prior: its logits' mean square (centred) per prefix, weighted as the loss (without a prior: all its logits; 0: none; README, Holding the network near the rule)
    seed: 0                      # seed of initialisation, batching, prefix sampling and the held-out share
    threads: 2                   # torch CPU threads
    device: cpu                  # where training runs: auto (a CUDA GPU where torch sees one), cpu or cuda

app:
  host: 0.0.0.0                  # network interface to listen on (0.0.0.0: all)
  port: 8080                     # TCP port of the web app
  lighting: environment          # the browser scene's light: environment (viser's image-based light) or plain (a sky light, no shadows: three times the frames where WebGL runs in software)

synthetic:                       # the synthetic worker (hrc_viz/data/synthetic.py), sampled at camera.rate_hz
  n_recordings: 215              # count, as in the paper
  n_subjects: 8                  # count of virtual subjects
  subject_duration: [1.0, 1.9]   # s, range of the subjects' mean reach durations
  duration_jitter: 0.12          # 1, lognormal sigma of one reach's duration around its subject's mean
  duration_limits: [0.8, 2.5]    # s, every reach lasts within this
  speed_skew: [0.8, 1.0]         # 1, time exponent of the minimum-jerk profile (< 1: speed peaks early, as in human reaches)
  subject_lift: [0.08, 0.20]     # m, range of the subjects' mid-reach lift (the ring is carried over the table)
  lift_jitter: 0.02              # m, std of one reach's lift around its subject's
  subject_bow: [-0.04, 0.04]     # m, range of the subjects' sideways bow of the path in the xy-plane (curvature)
  bow_jitter: 0.015              # m, std of one reach's bow around its subject's
  subject_divergence: [0.0, 0.15] # 1, fraction of the reach at which a subject starts to head for the slot rather than the casting model
  divergence_jitter: 0.05        # 1, std of that fraction per reach
  divergence_span: 0.45          # 1, fraction of the reach over which the aim moves from the model's centre to the slot
  subject_start_offset: 0.02     # m, half-width of the subjects' habitual start points around the start area's centre
  subject_end_offset: 0.0        # m, half-width of the subjects' habitual fingertip offsets from the slot at the end (0: none)
  subject_swerve: 0.0            # m, largest amplitude of a subject's S-shaped sideways swerve, sin(2 pi m) (0: none)
  subject_pause: [0.0, 0.0]      # s, range of the subjects' mid-reach hesitation ([0, 0]: none)
  subject_workplace: 0.0         # m, half-width (x and y) of where in the frame a subject works: their whole recorded reach, start and slots, moves by it (generate only; 0: none; README, Where a person works)
  start_jitter: 0.015            # m, half-width of one reach's start around its subject's
  goal_jitter: 0.004             # m, std of the fingertip's end point around the slot
  fingertip_height: 0.03         # m, fingertip above the slot at the end of the reach
  rest_samples: 3                # samples at rest at each end of a recording
  noise_std: 0.003               # m, Gaussian sensor noise per axis (MediaPipe + depth)
  outlier_prob: 0.01             # 1, chance per sample of a depth outlier
  outlier_depth: [0.05, 0.25]    # m, range of an outlier's error along the camera ray (too far)
  dropout_prob: 0.3              # 1, chance per recording of one short dropout (NaN samples)
  dropout_length: [1, 4]         # samples, range of a dropout's length
  camera_position: [-0.20, 0.60, 1.10] # m, the RGB-D camera (depth errors lie along its rays)

augment:                         # DMP augmentation of each split (section 4.1.1)
  train: 890                     # trajectories per split after augmentation (originals included)
  val: 300                       # trajectories
  test: 235                      # trajectories
  y0_noise: 1.0                  # 1, x std of the training recordings' start points
  g_noise: 0.5                   # 1, x within-slot std of the training recordings' end points
  tau_noise: 1.0                 # 1, x std of the training recordings' log-durations
  noise_std: 0.003               # m, Gaussian noise added to augmented positions
  smoothing: 5                   # samples, median window that removes outliers before DMP encoding
  integration_dt: 0.005          # s, largest Euler step when integrating augmented DMPs (sampled at the camera rate)
  shape_mix: 1.0                 # 1, largest share of the path shape (DMP weights) of another person's reach to the same slot blended into a copy (0: the paper's copies, which keep their source's shape; README, Mixing path shapes)

splits:
  n_splits: 5                    # count of random splits
  val_recordings: 43             # recordings per validation subset
  test_recordings: 43            # recordings per test subset (test subsets of different splits do not overlap)
