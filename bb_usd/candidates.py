"""Best of K: sample K candidate layouts per prompt in one batch, settle each (the attachment and
alignment step) and keep the one the verifier penalises least. `generate`, `bb-usd sample` and
the eval's chain rows all go through `best_layouts`, so they agree; completion (`build
--complete`) and `edit --regenerate` go through `best_completion`, which holds a user's boxes
fixed while the model fills in the rest. `second_pass` is the two-pass sampler: it holds a
winner's settled structure and resamples everything attached to it.

The metric scale of each candidate follows the rules (`bb_usd.rules.recover_metres`): a storey
count given (or stated in the prompt, with the function it states) or a height, else the
layout's own doors and windows.
"""

from __future__ import annotations

from dataclasses import dataclass

from bb_usd.attachment import Settled, settle
from bb_usd.errors import BBError, InputError
from bb_usd.layout import OPENINGS, Box, BoxLayout, Verdict
from bb_usd.model import defaults
from bb_usd.prompt import parse_prompt
from bb_usd.rules import recover_metres
from bb_usd.verifier import choose


@dataclass(frozen=True)
class Chosen:
    """One prompt's winner: its boxes as sampled (metres), settled, and the verdict."""

    sampled: list[Box]
    settled: Settled
    verdict: Verdict


def best_layouts(
    model,
    prompts: list[str],
    *,
    candidates: int,
    seed: int,
    settings,
    height_m: float | None = None,
    storeys: int | None = None,
    passes: int = defaults.PASSES,
) -> list[Chosen]:
    """The verifier's best of `candidates` samples for each prompt (`settings` are the model's
    SamplerSettings), and with `passes` 2 the two-pass sampler's second pass on each winner
    (seed + 1). Raises BBError when every candidate of a prompt is empty."""
    from bb_usd.model.sample import sample_layouts

    if candidates < 1:
        raise InputError(f"--candidates: must be at least 1, got {candidates}")
    if passes not in (1, 2):
        raise InputError(f"--passes: must be 1 or 2, got {passes}")
    groups = sample_layouts(model, prompts, n_per_prompt=candidates, seed=seed, settings=settings)
    out = []
    for prompt, group in zip(prompts, groups):
        stated = parse_prompt(prompt)
        pool: list[tuple[list[Box], Settled, int]] = []
        for unit in group:
            if not unit.boxes:
                continue
            sampled = recover_metres(unit, height_m, storeys or stated.storeys, stated.function)
            pool.append(
                (
                    sampled,
                    settle(sampled, storeys=storeys or stated.storeys),
                    sum(b.category in OPENINGS for b in sampled),
                )
            )
        if not pool:
            raise BBError(f"the model sampled only empty layouts for {prompt!r} with seed {seed}; try another --seed")
        index, verdict = choose([(settled, openings) for _, settled, openings in pool], stated)
        chosen = Chosen(sampled=pool[index][0], settled=pool[index][1], verdict=verdict)
        if passes == 2:
            chosen = second_pass(
                model, chosen, prompt, candidates=candidates, seed=seed + 1, settings=settings, storeys=storeys
            )
        out.append(chosen)
    return out


def best_completion(
    model,
    held: list[Box],
    prompt: str,
    *,
    candidates: int,
    seed: int,
    settings,
    exclude_new: frozenset[str] = frozenset(),
    storeys: int | None = None,
) -> Chosen:
    """The verifier's best of `candidates` completions of the boxes `held` (metres): the model
    samples everything else around them (inpainting, in the frame of the held boxes), new boxes
    of the categories in `exclude_new` are discarded, and the attachment step settles the rest
    without moving a held one (`storeys`, else the count the prompt states, as `settle` takes it).
    The held boxes come first in the result, exactly as given."""
    from bb_usd.model.sample import regenerate

    if candidates < 1:
        raise InputError(f"--candidates: must be at least 1, got {candidates}")
    if not held:
        raise InputError("completion: give at least one box to complete around")
    unit = BoxLayout.from_metric(held)
    completions = regenerate(
        model, unit, keep=list(range(len(held))), prompt=prompt, seed=seed, settings=settings, n=candidates
    )
    fixed = frozenset(range(len(held)))
    storeys = storeys or parse_prompt(prompt).storeys
    pool = []
    for completion in completions:
        sampled = [*held, *(b for b in completion.to_metric()[len(held) :] if b.category not in exclude_new)]
        pool.append(
            (sampled, settle(sampled, fixed, storeys), sum(b.category in OPENINGS for b in sampled[len(held) :]))
        )
    index, verdict = choose([(settled, openings) for _, settled, openings in pool], parse_prompt(prompt))
    return Chosen(sampled=pool[index][0], settled=pool[index][1], verdict=verdict)


# What the second pass holds: the structure the attachment step has closed and seated.
STRUCTURE = frozenset({"wall", "floor", "roof"})


def second_pass(
    model, first: Chosen, prompt: str, *, candidates: int, seed: int, settings, storeys: int | None = None
) -> Chosen:
    """The two-pass sampler's second pass: hold `first`'s settled walls, floors and roofs, and
    resample every other box (openings and what attaches to them; new structure is discarded)
    around them, best of
    `candidates` completions with `settings`' energy guidance. The verifier then keeps whichever
    of the two it penalises less, so the second pass never makes a building worse by its score.
    When the second pass wins, its record (ids, dropped, added, verdict) is the one kept: the
    boxes it held are renumbered first."""
    held = [b for b in first.settled.boxes if b.category in STRUCTURE]
    if not held:
        return first
    again = best_completion(
        model, held, prompt, candidates=candidates, seed=seed, settings=settings, exclude_new=STRUCTURE, storeys=storeys
    )
    if again.verdict.penalty >= first.verdict.penalty:
        return first
    return Chosen(
        sampled=again.sampled, settled=again.settled, verdict=again.verdict.model_copy(update={"second_pass": True})
    )
