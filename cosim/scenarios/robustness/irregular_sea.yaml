# Robustness set (one case of ../../sweeps/robustness.yaml, which runs them all: python cosim/sweep.py
# cosim/sweeps/robustness.yaml): the main job (../paper_controlled_multibody.yaml: +6.5 kg unknown to the controller
# ramped in over 30 s, eq. (25) waves from t = 40 s ramped in over 5 s, metric windows 70-170 s, configuration
# mechanism) with ONE change, the fields below. Animation off (keeps the run short). The controller FMU's gains are the
# committed design (fmu/design/gains.json, designed at the default parameters): a plant change here is unknown to the
# controller.
#
# Varies: the deck motion: an irregular sea instead of eq. (25). Reported, not pass/fail: the internal model is
# tuned to eq. (25)'s frequencies, a real sea has a continuous spectrum. irregular_sea.csv is a JONSWAP sea
# (Hs 2.5 m, Tp 8 s, gamma 3.3, waves 135 deg off the bow) through a ship-like heave/roll/pitch/yaw response
# (model/sea_state.py documents the model), quiet until t = 40 s, ramped in over 5 s, scaled so that with the
# top held at home the largest leg excursion over the record is 45 mm (of the 60 mm stroke). Regenerate it with
# (from the repository root; seed 1 and every other option at its default):
#
#   python -m model.sea_state --seed 1 --out cosim/scenarios/robustness/irregular_sea.csv
#
# (tests/test_sea_state.py checks that the shipped file equals what this command writes.)
# Metric windows: a tabulated motion has no wave start in the schema, so the windows start at the payload ramp's
# end (30 s) + settling_time; settling_time 40 s gives the main job's 70-170 s (20 windows of 2 pi / sigma_p = 5 s;
# the spectral split at 0 / sigma_p / 2 sigma_p means little on an irregular sea).
extends: ../paper_controlled_multibody.yaml
description: "Robustness (reported): irregular sea (JONSWAP Hs 2.5 m, Tp 8 s through a ship-like response, seed 1)"
base_motion:
  type: csv
  path: irregular_sea.csv
metrics:
  settling_time: 40.0  # 30 s payload ramp + 40 s = 70 s, as in the main job
outputs:
  animation: false
