# One joint controller's step record: what one control step saw and computed.
# Published on /<joint>/controller_state, one message per answered /joint_states sample.
# Fields after `joint` are the step record of exo_control.laws.FIELDS, same order, names
# lower-cased (E_hat -> e_hat, F_hat -> f_hat: msg field names are lower case).
# Units below are for the revolute joints of the model; "first-order laws" are
# mfc, nftsmc and mfanftsmc, "tde2" the second-order time-delay-estimation law.

# stamp: the stamp of the /joint_states sample this step answered (sim time);
# frame_id: unused (empty)
std_msgs/Header header
# the actuated joint this controller drives (e.g. left_knee_fe)
string joint

# rad: desired joint position q_d of step k (gait reference at the state's stamp)
float64 q_d
# rad/s: desired joint velocity qdot_d of step k
float64 qdot_d
# rad: measured joint position q of step k
float64 q
# rad/s: measured joint velocity qdot of step k
float64 qdot
# rad: tracking error e = q_d - q (= x2)
float64 e
# rad*s: integral of the error, x1_k = x1_{k-1} + T*e_k (T = 1 ms)
float64 x1
# sliding variable of step k (computed for every law from its sigma parameters):
# first-order laws s = x1 + sigma1*x1^[phi] + sigma2*e^[gamma] (nominally rad*s);
# tde2 s = e + sigma1*e^[phi] + sigma2*de^[gamma], de = qdot_d - qdot (nominally rad)
float64 s
# switching gain used in this step's torque: E_hat_{k-1} for the adaptive laws
# (mfanftsmc, tde2), the constant E for nftsmc, 0 for mfc;
# rad/s for the first-order laws, rad/s^2 for tde2
float64 e_hat
# time-delay estimate of the lumped unknown dynamics used in this step:
# first-order laws F_hat = qdot_{k-1} - alpha*tau_{k-1} (rad/s);
# tde2 F_hat = (qdot_k - qdot_{k-1})/T - tau_{k-1}/M_bar (rad/s^2)
float64 f_hat
# N*m: torque the law computed, before saturation
float64 tau_unsat
# N*m: applied torque, tau_unsat clipped to +/-tau_max (the effort command's value)
float64 tau
