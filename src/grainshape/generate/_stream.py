"""The candidate loop of a generator: batches of candidates, rejection, accepted grains cut into
pieces in stream order.

**Rejection.** Nothing in the statistical model forbids combinations of coefficients that give a
negative radius (the surface would pass through the centre: not a grain). Every generated grain
whose radii are not all finite and at least ``radius_floor`` is rejected and redrawn. The default
floor is ``DEFAULT_FLOOR_FRACTION = 5 %`` of the smallest radius of the training grains (all of
their directions): real grains never come that close to their centroid (on the 132 embedded
stones the smallest radius of a grain is 0.30 to 0.53 (median) of its mean radius, and the floor
is 0.057 cm for mean radii near 4.8 cm), so the floor removes only non-physical, nearly pinched
or inverted shapes and does not truncate the distribution of plausible grains (about 0.1 % of
the candidates are rejected on the stones with the default generator).
The rejection rate is reported with every sample; above ``MAX_REJECTION = 99 %`` sampling stops
with a :class:`~grainshape.errors.GrainshapeError`.

With a calibration the descriptors of every valid candidate are measured to decide whether it
is kept (:meth:`GrainGenerator._accept`), in order and only as far as the grains still needed
(the last batch of a block, and every batch of a short run, is measured in part: a run of 10
grains measures about 40 candidates, not 1024); the convex hulls of the kept ones are carried
with them (:attr:`GeneratedGrains.hull_volume`), so their convexity is not computed twice. The
rejection rate of the limit counts the candidates decided.
"""

from __future__ import annotations

from collections.abc import Iterator

import numpy as np

from ..errors import GrainshapeError
from ._grains import BATCH, MAX_REJECTION, GeneratedGrains

__all__ = ["draw", "pieces"]


def draw(gen, n: int, rng: np.random.Generator, chunk, max_rounds: int | None,
         alloc=None, scratch: list | None = None
         ) -> Iterator[tuple[np.ndarray, np.ndarray, np.ndarray | None, int]]:
    """Yield ``(radii, coefficients, hull_volume, n_drawn_so_far)`` pieces of accepted grains of
    the generator ``gen``, ``n`` in all, drawn continuously from ``rng``: pieces of ``chunk``
    grains, or of ``chunk(emitted)`` grains when ``chunk`` is a callable of the number already
    yielded. ``hull_volume`` holds the convex-hull volumes the calibration measured (None
    without one that needs hulls). ``alloc(size, m, k)``, when given, returns the ``(size, m)``
    and ``(size, k)`` arrays a piece is written into; ``scratch`` (a list) keeps the candidate
    buffer from one block's stream to the next."""
    accepted = 0
    drawn = 0
    rounds = 0
    kept_in_batches = 0   # every kept candidate of the drawn batches (rate estimate)
    examined = 0          # candidates decided: whole batches, but the part of a last batch
    #                       a calibration measured (_accept)
    m = None
    candidates = scratch[0] if scratch else None   # one (BATCH, M) buffer for every batch
    out_r = out_c = out_h = None        # the chunk being filled, written in place
    buffered = 0
    while accepted < n:
        if max_rounds is not None and rounds >= max_rounds:
            raise GrainshapeError(
                f"sampling stopped after `max_rounds`={max_rounds} batches of {BATCH} candidates: "
                f"{accepted} of {n} grains accepted (rejection rate "
                f"{1 - accepted / max(drawn, 1):.1%}); raise max_rounds"
            )
        coeffs, radii = gen._candidates(rng, candidates)
        if candidates is None and radii.flags.c_contiguous and radii.dtype == np.float64 \
                and radii.shape[0] == BATCH:
            candidates = radii
            if scratch is not None:
                scratch.append(radii)
        rounds += 1
        kept, hull, seen = gen._accept(radii, rng, n - accepted)
        examined += seen
        idx = np.flatnonzero(kept)
        kept_in_batches += len(idx)
        before = drawn
        need = n - accepted
        if len(idx) >= need:
            idx = idx[:need]
            drawn += int(idx[-1]) + 1
        else:
            drawn += BATCH
        accepted += len(idx)
        rate = 1.0 - kept_in_batches / examined
        if rate > MAX_REJECTION:
            raise GrainshapeError(
                f"{rate:.2%} of {examined} generated candidates were rejected "
                f"(a radius below radius_floor={gen.radius_floor_:.4g} {gen._unit()} or not "
                "finite" + ("" if gen.calibration_ is None else ", or by the calibration on "
                            f"{list(gen.calibrate)}") + f"): the {gen.copula}/{gen.marginal} "
                f"model with {gen.n_modes_} modes does not produce valid grains; lower "
                "radius_floor, use fewer modes or another marginal"
            )
        # Emit full chunks in stream order, cutting the accepted candidates of this batch.
        if gen.is_paper_method:
            r_ok, c_ok = radii, coeffs[idx]           # rows idx of radii, taken below
            rows = idx
        else:   # output coefficients from all accepted rows at once, as they always were
            r_ok = radii[idx]
            c_ok = gen._output_coefficients(r_ok, coeffs[idx])
            rows = np.arange(len(idx))
        m = radii.shape[1]
        start = 0
        while start < len(idx):
            if out_r is None:
                emitted = accepted - len(idx) + start
                size = min(chunk(emitted) if callable(chunk) else chunk, n - emitted)
                if alloc is None:
                    out_r = np.empty((size, m))
                    out_c = np.empty((size, c_ok.shape[1]))
                else:
                    out_r, out_c = alloc(size, m, c_ok.shape[1])
                out_h = None if hull is None else np.empty(size)
            take = min(len(out_r) - buffered, len(idx) - start)
            np.take(r_ok, rows[start:start + take], axis=0,
                    out=out_r[buffered:buffered + take])
            out_c[buffered:buffered + take] = c_ok[start:start + take]
            if out_h is not None:
                out_h[buffered:buffered + take] = hull[idx[start:start + take]]
            buffered += take
            start += take
            if buffered == len(out_r):
                # n_drawn counted up to the last grain of this chunk.
                yield out_r, out_c, out_h, before + int(idx[start - 1]) + 1
                out_r = out_c = out_h = None
                buffered = 0


def pieces(gen, blocks, root, chunk: int, max_rounds) -> Iterator[GeneratedGrains]:
    """The :class:`GeneratedGrains` of the stream's ``blocks`` cut into pieces of ``chunk``
    grains (:meth:`GrainGenerator.sample_iter`)."""
    parts: list[tuple] = []
    held = 0                    # grains in ``parts``
    first = 0                   # stream index of the first of them
    drawn = 0                   # candidates drawn up to the last grain held
    scratch: list[np.ndarray] = []
    for block in blocks:
        before = drawn          # candidates of the blocks before this one

        def piece(pos, start=block.start):
            return chunk - (start + pos) % chunk    # up to the next cut of the output

        for r, c, h, d in draw(gen, block.size, block.rng(), piece, max_rounds,
                               scratch=scratch):
            parts.append((r, c, h))
            held += len(r)
            drawn = before + d
            if held == chunk:
                yield _joined(gen, parts, drawn, root, first)
                first += held
                parts, held = [], 0
    if held:
        yield _joined(gen, parts, drawn, root, first)


def _joined(gen, parts, drawn: int, root, first: int) -> GeneratedGrains:
    if len(parts) == 1:
        radii, coeffs, hull = parts[0]
    else:
        radii = np.concatenate([p[0] for p in parts])
        coeffs = np.concatenate([p[1] for p in parts])
        hull = None if parts[0][2] is None else np.concatenate([p[2] for p in parts])
    return gen._grains(radii, coeffs, drawn, first + len(radii), root, first=first,
                       hull_volume=hull)
