// The one declaration of every struct and constant that fleet.c and Python share.
//
// fleet.c expands each list below into its struct or enum; formation_mj/native/header.py
// reads this file and builds the ctypes mirrors (native/structs.py) and the Python names
// of the codes from the same lists, so a field cannot be added, dropped or reordered on
// one side only. At load, every field offset and every struct size is compared with the
// compiled library's (fm_layout).
//
// A field is FIELD(KIND, name). KIND is one of
//   INT, LONG, DOUBLE          int, long, double
//   DOUBLE2, DOUBLE4           double[2], double[4]
//   COEFFS                     fm_coeffs (nested)
//   IN_INT, IN_DOUBLE          const int*, const double* (read by C)
//   OUT_INT, OUT_DOUBLE, OUT_BYTE   int*, double*, unsigned char* (written by C)
// A code is CODE(NAME, value). Comments are C comments; header.py ignores them.

#ifndef FORMATION_MJ_FLEET_H_
#define FORMATION_MJ_FLEET_H_

// vessel.coefficients: the paper's model of every vessel, (n, 3) arrays
#define FM_COEFFS_FIELDS(FIELD) \
  FIELD(IN_DOUBLE, m)           /* (n, 3) m11, m22, m33 */ \
  FIELD(IN_DOUBLE, d)           /* (n, 3) d11, d22, d33 */ \
  FIELD(IN_DOUBLE, alpha)       /* (n, 3) damping exponents */

// plants/mujoco_plant.py: the passive-force callback of one MuJoCo plant
#define FM_FORCES_FIELDS(FIELD) \
  FIELD(INT, n) \
  FIELD(IN_INT, qadr)           /* (n, 3) qpos addresses of x, y, yaw */ \
  FIELD(IN_INT, dadr)           /* (n, 3) dof addresses */ \
  FIELD(IN_DOUBLE, mass)        /* (n, 3) body (m, m, izz) of the compiled model */ \
  FIELD(COEFFS, plant)          /* the simulated models */ \
  FIELD(INT, fluid)             /* 1: MuJoCo's fluid model does the hydrodynamics */ \
  /* disturbances.DisturbanceField: constant + sinusoids + steps/gusts, body frame */ \
  FIELD(IN_DOUBLE, dconst)      /* (n, 3) */ \
  FIELD(INT, nterm) \
  FIELD(IN_INT, tindex)         /* (nterm, 2) vessel, axis */ \
  FIELD(IN_DOUBLE, tamp)        /* (nterm,) */ \
  FIELD(IN_DOUBLE, tomega) \
  FIELD(IN_DOUBLE, tphase) \
  FIELD(INT, npulse) \
  FIELD(IN_DOUBLE, pulse)       /* (npulse, 5) vessel, axis, amplitude, start, length (0: step) */ \
  /* current.Current: V0 + G p + A sin(2 pi t / T) */ \
  FIELD(INT, current) \
  FIELD(DOUBLE2, cv0) \
  FIELD(DOUBLE4, cg) \
  FIELD(DOUBLE2, camp) \
  FIELD(DOUBLE, cperiod) \
  /* the hulls' surge motors (plants.mjcf: applied here, not compiled) */ \
  FIELD(IN_DOUBLE, thrust_dir)  /* (n, 3) body-frame force x, y and moment z per newton */ \
  FIELD(IN_DOUBLE, thrust)      /* (n,) held surge force, N */ \
  /* crafts (dynamics.maneuvering, plants.craft): with craft = 1 they replace the paper's model */ \
  FIELD(INT, craft) \
  FIELD(IN_DOUBLE, cmass)       /* (n, 4) m11, m22, m23, m33 */ \
  FIELD(IN_DOUBLE, clinear)     /* (n, 5) X_u, Y_v, Y_r, N_v, N_r */ \
  FIELD(IN_DOUBLE, cmodulus)    /* (n, 10) X_|u|u, X_uuu, Y_|v|v, Y_|r|v, Y_|v|r, Y_|r|r, N_|v|v, N_|r|v, N_|v|r, N_|r|r */ \
  FIELD(IN_DOUBLE, ccross)      /* (n, 3) cross-flow drag: -rho/2 T Cd, length, strips (0: none) */ \
  FIELD(IN_INT, tfirst)         /* (n + 1,) each craft's first thruster */ \
  FIELD(IN_DOUBLE, tconfig)     /* (P, 3) body force x, y and moment z per newton of each thruster */ \
  FIELD(IN_DOUBLE, tcoef)       /* (P, 2) thrust coefficient ahead, astern, N/(rad/s)^2 */ \
  FIELD(IN_INT, tact)           /* (P,) data.act address of each thruster's shaft speed */ \
  /* environment.EnvironmentField on crafts: waves (first order, drift) and wind, body forces */ \
  FIELD(INT, nwave)             /* wave components (0: no sea) */ \
  FIELD(IN_DOUBLE, wave)        /* (6, nwave) rows: amplitude, omega, k cos beta, k sin beta, k, phase */ \
  FIELD(IN_DOUBLE, wbeta)       /* (2, nwave) rows: cos beta, sin beta */ \
  FIELD(IN_DOUBLE, whull)       /* (n, 7) L, B, surge mass, sway mass, surge damping, sway damping (per L), L^2 / 2 */ \
  FIELD(IN_DOUBLE, wcomp)       /* (n, 2, nwave) rows: draft mean (1 - e^-kT) / kT, a sqrt(rho g R^2 / 2) */ \
  FIELD(INT, air)               /* 1: wind */ \
  FIELD(INT, ngust) \
  FIELD(IN_DOUBLE, gust)        /* (3, ngust) rows: amplitude m/s, omega rad/s, phase rad */ \
  FIELD(DOUBLE, air_speed)      /* mean, m/s */ \
  FIELD(DOUBLE2, air_dir)       /* cos, sin of the direction it blows toward */ \
  FIELD(IN_DOUBLE, airhull)     /* (n, 8) A_F, A_L, L, s_L, CD_t, CD_l head, CD_l stern, delta */ \
  FIELD(INT, threads)           /* threads for the environment's loads of a large fleet (1: none) */

// The gains of controller.Gains that C reads, in this order (native/structs.py sets them by name)
#define FM_GAIN_FIELDS(FIELD) \
  FIELD(DOUBLE, lambda1) \
  FIELD(DOUBLE, lambda2) \
  FIELD(DOUBLE, lambda3) \
  FIELD(DOUBLE, k1) \
  FIELD(DOUBLE, k2) \
  FIELD(DOUBLE, k3) \
  FIELD(DOUBLE, epsilon) \
  FIELD(DOUBLE, psi_ratio_bound) \
  FIELD(DOUBLE, yaw_gain_bound) \
  FIELD(DOUBLE, sway_gain) \
  FIELD(DOUBLE, slope_scale) \
  FIELD(DOUBLE, target_bound) \
  FIELD(DOUBLE, target_filter)

// network.NetworkController with a perfect network, and simulation.run's loop
#define FM_LOOP_FIELDS(FIELD) \
  FIELD(INT, n) \
  FIELD(INT, leader) \
  FIELD(COEFFS, nominal) \
  /* leader.LeaderSchedule and LeaderAutopilot */ \
  FIELD(INT, nseg) \
  FIELD(IN_DOUBLE, seg)         /* (nseg, 3) duration, surge speed, yaw rate */ \
  FIELD(DOUBLE, transition) \
  FIELD(DOUBLE, start_speed) \
  FIELD(DOUBLE, start_yaw_rate) \
  FIELD(DOUBLE, autopilot_gain) \
  /* controller.Gains and reference.ReferenceOptions */ \
  FM_GAIN_FIELDS(FIELD) \
  FIELD(INT, yaw_law)           /* FM_YAW_LAWS */ \
  FIELD(INT, low_speed)         /* FM_LOW_SPEED */ \
  FIELD(DOUBLE, sigma) \
  FIELD(DOUBLE, max_yaw_rate) \
  FIELD(INT, initial_heading)   /* FM_HEADINGS */ \
  FIELD(DOUBLE, period)         /* control period, s */ \
  /* topology: followers in breadth-first order and their links */ \
  FIELD(INT, nf) \
  FIELD(IN_INT, order)          /* (nf,) vessel index of each follower */ \
  FIELD(IN_INT, link_start)     /* (nf + 1,) */ \
  FIELD(IN_INT, neighbour)      /* (nlinks,) vessel index */ \
  FIELD(IN_DOUBLE, weight)      /* (nlinks,) */ \
  FIELD(IN_DOUBLE, offset)      /* (nlinks, 2) */ \
  /* formation.Formation (time-varying offsets, Remark 2); 0: the constant offsets above */ \
  FIELD(INT, timevarying) \
  FIELD(INT, leader_frame)      /* 1: offsets turn with the leader's reference heading */ \
  FIELD(INT, nshapes) \
  FIELD(IN_DOUBLE, shape_start) /* (nshapes,) s */ \
  FIELD(IN_DOUBLE, shape_offset) /* (nshapes, nlinks, 2) each shape's s_i - s_j, m */ \
  FIELD(DOUBLE, shape_transition) /* s */ \
  /* MuJoCo */ \
  FIELD(IN_INT, qadr) \
  FIELD(IN_INT, dadr) \
  FIELD(IN_INT, aadr)           /* (n,) yaw actuator ids */ \
  FIELD(IN_DOUBLE, gear)        /* (n, 2) nominal m11, m33 */ \
  FIELD(OUT_DOUBLE, thrust)     /* (n,) held surge force, N: fm_forces' thrust */ \
  FIELD(IN_DOUBLE, surge_limit) /* (n,) abs(surge force) limit, N (inf: none) */ \
  FIELD(INT, substeps) \
  FIELD(DOUBLE, step)           /* physics step, s */ \
  FIELD(INT, wind)              /* mujoco-fluid with a current: MuJoCo's wind, held per period */ \
  FIELD(DOUBLE2, wv0) \
  FIELD(DOUBLE2, wamp) \
  FIELD(DOUBLE, wperiod) \
  /* network.NetworkFaults; draws keyed by (fault_seed, instant, link, component): draws.py */ \
  FIELD(INT, faulty)            /* 0: a perfect network */ \
  FIELD(DOUBLE, position_noise) /* m */ \
  FIELD(DOUBLE, velocity_noise) /* m/s */ \
  FIELD(DOUBLE, loss_probability) \
  FIELD(INT, delay_steps) \
  FIELD(LONG, fault_seed) \
  FIELD(OUT_DOUBLE, held)       /* (nlinks, FM_MSG) last message received on each link */ \
  FIELD(OUT_INT, has_held)      /* (nlinks,) */ \
  FIELD(OUT_DOUBLE, sent)       /* (max(1, delay_steps), n, FM_MSG) ring of the last instants' messages */ \
  FIELD(INT, sent_count)        /* instants in the ring */ \
  FIELD(INT, sent_head)         /* its slot of the oldest */ \
  FIELD(LONG, instant)          /* control instants stepped so far */ \
  /* agents (formation_mj.rl): followers whose input is given instead of computed by the law */ \
  FIELD(IN_INT, agent)          /* (nf,) 1: follower f holds its row of agent_tau */ \
  FIELD(OUT_DOUBLE, agent_tau)  /* (nf, 2) tau1 m/s^2, tau2 rad/s^2 (fm_step_copies fills it) */ \
  FIELD(OUT_DOUBLE, received)   /* (nlinks, FM_MSG) the message each link delivered at the last instant */ \
  /* controller state */ \
  FIELD(OUT_DOUBLE, theta_bar)  /* (nf,) */ \
  FIELD(OUT_INT, theta_set)     /* (nf,) */ \
  FIELD(OUT_DOUBLE, last)       /* (nf, 2) omega_bar, omega_bar_dot of the last update */ \
  FIELD(OUT_DOUBLE, target)     /* (nf,) alpha_f of the backstepping law */ \
  FIELD(OUT_INT, target_set)    /* (nf,) */ \
  FIELD(INT, leader_set) \
  FIELD(DOUBLE, leader_heading0) \
  FIELD(OUT_DOUBLE, previous)   /* (n, FM_MSG) last instant's messages */ \
  FIELD(OUT_INT, has_previous)  /* (n,) */ \
  FIELD(LONG, physics_steps)    /* taken so far */ \
  FIELD(LONG, contact_steps)    /* physics steps that ended with a hull contact ([mujoco] collisions) */ \
  FIELD(LONG, contact_onsets)   /* contacts that began: steps with one after a step without */ \
  FIELD(LONG, touching)         /* whether the last step ended with a contact */

// simulation.run's preallocated record, written in place
#define FM_RECORD_FIELDS(FIELD) \
  FIELD(OUT_DOUBLE, poses)      /* (K, n, 3) */ \
  FIELD(OUT_DOUBLE, velocities) /* (K, n, 3) */ \
  FIELD(OUT_DOUBLE, inputs)     /* (K, n, 2) */ \
  FIELD(OUT_DOUBLE, z)          /* (K, nf, 3) */ \
  FIELD(OUT_DOUBLE, errors)     /* (K, nf, 3) */ \
  FIELD(OUT_DOUBLE, references) /* (K, nf, 3) */ \
  FIELD(OUT_DOUBLE, psi)        /* (K, nf) */ \
  FIELD(OUT_BYTE, low_speed)    /* (K, nf) */ \
  FIELD(OUT_DOUBLE, sway_residual) /* (K, nf) the residual of (12), m/s^2 */

// What fm_run returns (simulation.NativeStatus)
#define FM_STATUS(CODE) \
  CODE(OK, 0) \
  CODE(WARNING, 1)              /* MuJoCo raised a warning */ \
  CODE(NONFINITE, 2)            /* non-finite or huge MuJoCo state */ \
  CODE(BAD_INPUT, 3)            /* non-finite control input */ \
  CODE(YAW_SINGULAR, 4)         /* literal (23) with z3 == 0; detail = Psi * z2 */ \
  CODE(SPEED_SINGULAR, 5)       /* literal (12) with vx_bar == 0 */

// FM_MSG: the doubles of one message (broadcast.Broadcast), every message of fleet.c and of
// the fm_loop buffers above (held, sent, previous); slot by slot:
//   [0]       heading theta_j, rad
//   [1], [2]  world-frame velocity p_dot_j (x, y), m/s
//   [3], [4]  world-frame acceleration (x, y), m/s^2
//   [5], [6]  world-frame jerk (x, y), m/s^3          ([0]-[6]: fleet.c's broadcast)
//   [7]       1: it carries a formation frame (Broadcast.frame), 0: it does not
//   [8]-[11]  that frame: psi, rad, and its first three derivatives, rad/s, rad/s^2, rad/s^3
//             (the leader's leader_frame; a follower relays what it received, received_frame;
//             all zero when [7] is 0)
#define FM_SIZES(CODE) CODE(MSG, 12)

// controller.YAW_LAWS, reference.LOW_SPEED and ReferenceOptions.initial_heading
#define FM_YAW_LAWS(CODE) CODE(literal, 0) CODE(bounded, 1) CODE(backstepping, 2)
#define FM_LOW_SPEED(CODE) CODE(literal, 0) CODE(regularized, 1) CODE(bounded, 2)
#define FM_HEADINGS(CODE) CODE(neighbours, 0) CODE(own, 1) CODE(motion, 2)

// C types of the kinds
#define FM_TYPE_INT int
#define FM_TYPE_LONG long
#define FM_TYPE_DOUBLE double
#define FM_TYPE_DOUBLE2 double
#define FM_TYPE_DOUBLE4 double
#define FM_TYPE_COEFFS fm_coeffs
#define FM_TYPE_IN_INT const int*
#define FM_TYPE_IN_DOUBLE const double*
#define FM_TYPE_OUT_INT int*
#define FM_TYPE_OUT_DOUBLE double*
#define FM_TYPE_OUT_BYTE unsigned char*
#define FM_DIM_INT
#define FM_DIM_LONG
#define FM_DIM_DOUBLE
#define FM_DIM_DOUBLE2 [2]
#define FM_DIM_DOUBLE4 [4]
#define FM_DIM_COEFFS
#define FM_DIM_IN_INT
#define FM_DIM_IN_DOUBLE
#define FM_DIM_OUT_INT
#define FM_DIM_OUT_DOUBLE
#define FM_DIM_OUT_BYTE

#define FM_DECLARE(kind, name) FM_TYPE_##kind name FM_DIM_##kind;

typedef struct { FM_COEFFS_FIELDS(FM_DECLARE) } fm_coeffs;
typedef struct { FM_FORCES_FIELDS(FM_DECLARE) } fm_forces;
typedef struct { FM_LOOP_FIELDS(FM_DECLARE) } fm_loop;
typedef struct { FM_RECORD_FIELDS(FM_DECLARE) } fm_record;

#define FM_ENUM_STATUS(NAME, value) FM_##NAME = value,
enum { FM_STATUS(FM_ENUM_STATUS) };
#define FM_ENUM_SIZE(NAME, value) FM_##NAME = value,
enum { FM_SIZES(FM_ENUM_SIZE) };
#define FM_ENUM_YAW_LAW(NAME, value) FM_YAW_##NAME = value,
enum { FM_YAW_LAWS(FM_ENUM_YAW_LAW) };
#define FM_ENUM_LOW_SPEED(NAME, value) FM_SPEED_##NAME = value,
enum { FM_LOW_SPEED(FM_ENUM_LOW_SPEED) };
#define FM_ENUM_HEADING(NAME, value) FM_HEADING_##NAME = value,
enum { FM_HEADINGS(FM_ENUM_HEADING) };

#endif  // FORMATION_MJ_FLEET_H_
