"""The sampler settings the shipped model is used with, in one torch-free place so the CLI, the
pipeline and the sampler agree.

GUIDANCE was chosen on the val split (never test) by the lowest layout-space FD over 1, 2 and 3:
`bb-usd eval --quick --split val --no-speed --seeds 0 --no-paraphrased --guidance G` for each G,
reports in docs/eval/tuning/. For the shipped model val layout FD was 13.46, 16.72, 24.16 at 1,
2, 3 (floating openings 28.3, 30.2, 30.6 %; storeys within one 70.6, 66.2, 64.7 %), so
guidance buys nothing here, and at 1 the unconditional pass is skipped (half the cost).

STEPS was chosen on val for the time of warm `generate` (best of 8, two passes): over 60 val
prompts and seeds 0 and 1 (`docs/eval/tuning/steps/`), 30 DDIM steps took 0.65x the sampling
time of 50 and gave the same buildings within noise (dropped openings 4.4 -> 3.3 %, wall ends
meeting 98.1 -> 97.0 %, storeys within one 98.8 -> 96.5 %, exact 80.2 -> 82.6 %, chimneys 82.1 ->
78.6 %, balconies 95.0 -> 97.5 %); 20 steps dropped 5.5 % of the openings. The cost is image
realism: on 100 val prompts the chain's last row has image FD 18.83 at 50 steps and 22.80 at 30
(`docs/eval/tuning/steps/chain-50`, `chain-30`), the price of warm `generate` under 5 s.
"""

from typing import Literal

Sampler = Literal["ddpm", "ddim"]

SAMPLER: Sampler = "ddim"
STEPS = 30
GUIDANCE = 1.0

# Energy guidance (`bb_usd.model.energies`): on by default in generate and sample; the weights
# and span were chosen on the val split (README, "Buildings that hold together").
ENERGY_GUIDANCE = True
ENERGY_WEIGHTS = (("attachment", 0.5), ("support", 0.3), ("overlap", 0.3))
ENERGY_SPAN = 0.3
ENERGY_ITERATIONS = 2

# Best of K (`bb_usd.candidates`): candidates sampled in one batch for generate; the verifier keeps
# the best. Chosen so that warm generate stays under 5 s here (`bb-usd bench generate`).
CANDIDATES = 8
# The two-pass sampler (`bb_usd.candidates.second_pass`): 2 holds the first pass's settled
# structure and resamples the rest. On val (100 prompts, K = 8) it raised exact storeys from 70.6
# to 88.2 %, chimneys from 77.3 to 86.4 % and stairs from 75 to 87.5 %, cost one balcony prompt of
# 33 and left the structure equal, for 1.75x the sampling time.
PASSES = 2
