"""The sampler settings the shipped model is used with, in one torch-free place so the CLI, the
pipeline and the sampler agree.

GUIDANCE was chosen on the val split (never test) by the lowest layout-space FD over 1, 2, 3
and 4: `bb-usd eval --quick --split val --no-speed --guidance G` for each G, reports in
model/tuning/. Val layout FD was 18.97, 22.05, 33.71 at 1, 2, 3: guidance trades distribution
fidelity for prompt adherence, and at 1 the unconditional pass is skipped (half the cost).
"""

SAMPLER = "ddim"
STEPS = 50
GUIDANCE = 1.0
