# docs/fidelity.md §18.3 (issue 24): the anticipation preset on seed 1 with the counterfactual diagnostics (which change no decision: the KPIs must equal def1_joint seed 1 of i24-screen).
nice -n 10 python -m sumo_ridepool sweep scenarios/manhattan.sumocfg --preset anticipation --seeds 1 --workers 1 --out sweeps/i24-preset-cf \
 --variant "anticipation_cf:anticipation.counterfactual=true"
python -m sumo_ridepool doc-tables --store sweeps/i24-preset-cf docs/sweeps/i24-preset-cf
# CPU (/usr/bin/time): 58.55 s user + 2.65 s system, 2:17.39 wall
