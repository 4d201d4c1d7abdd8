# The gait mode and the slow-to-fast switch of eqs. (25)-(26), as the gait node holds them.
# Published on /gait/mode (transient-local) whenever the mode changes; a latecomer
# gets the newest one.

# The values of `mode`, in the order a switch goes through them (exo_graph.contract.MODES).
string MODE_SLOW=slow
string MODE_TRANSITION=transition
string MODE_FAST=fast

# sim time at which the gait node saw this mode start (the /clock time it
# published at; 0 for the initial slow mode)
builtin_interfaces/Time stamp
# slow: t <= Ts (or no switch scheduled); transition: Ts < t <= Ts + T0 (the
# eq. (26) blend); fast: t > Ts + T0. Returning from fast to slow is not part of
# eqs. (25)-(26): the sequence is slow -> transition -> fast, once.
string mode
# s of sim time: Ts, when the slow-to-fast transient starts (from the intention
# `fast` on /gait/intention, at the first instant not yet covered by a published
# reference chunk, or from the parameter switch_at); NaN before a switch is
# scheduled
float64 switch_time
# s of sim time: Ts + T0, the end of the transient, where the fast mode starts
# (T0 = the switch's transient, 1 s by default); NaN before a switch is scheduled
float64 transient_end
