"""Discretisation of the continuous evidence into the network's states.

The paper does not say how its continuous evidence was discretised. We use equal-frequency
(quantile) cut points computed on the training points of each variable:

* ``P(INT | CE)`` has one CPD column per combination of causal states, so the number of
  columns grows as the product of the bin counts; quantile bins maximise the occupancy of the
  sparsest marginal bin, which keeps as many columns as possible supported by data (the prior
  handles the rest);
* the evidence is skewed (time to intersection has a long tail of far/slow vehicles), so equal
  width bins would spend most states on a handful of points.

Values outside the training range fall into the first or last bin (clipping); the caller
counts them. Relative speed has one extra, last state "no leader": NaN relative speed (no
front vehicle) and a leader farther than ``max_leader_gap_m`` (it no longer constrains the
decision) both map to it.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from yieldpred_ros.core.errors import ConfigError
from yieldpred_ros.core.types import FloatArray, IntArray


@dataclass(frozen=True)
class VariableBins:
    """Cut points of one evidence node."""

    name: str
    #: Interior cut points, strictly ascending, finite: state k is edges[k-1] <= x < edges[k].
    edges: tuple[float, ...]
    #: Range of the training values; values outside it are clipped into the edge bins.
    lo: float
    hi: float
    #: True for relative speed: one extra last state for "no leader".
    no_leader_state: bool = False

    @property
    def n_value_states(self) -> int:
        """States for finite values (excluding the no-leader state)."""
        return len(self.edges) + 1

    @property
    def n_states(self) -> int:
        return self.n_value_states + (1 if self.no_leader_state else 0)

    @property
    def no_leader_index(self) -> int:
        """Index of the no-leader state (only meaningful when ``no_leader_state``)."""
        return self.n_value_states

    def state_labels(self) -> list[str]:
        """Human-readable state names, e.g. '[-inf, 1.20)'."""
        bounds = [-np.inf, *self.edges, np.inf]
        labels = [f"[{bounds[k]:.3g}, {bounds[k + 1]:.3g})" for k in range(self.n_value_states)]
        if self.no_leader_state:
            labels.append("no leader")
        return labels

    def digitize(
        self, values: FloatArray, no_leader: np.ndarray | None = None
    ) -> tuple[IntArray, np.ndarray]:
        """States of ``values`` and a mask of values clipped into an edge bin.

        ``no_leader`` (bool per row) forces the no-leader state; NaN does too for a variable
        with a no-leader state. Non-finite values must be screened out by the caller before
        (their state is 0 here, never an out-of-range index).
        """
        x = np.asarray(values, dtype=np.float64)
        finite = np.isfinite(x)
        xs = np.where(finite, x, 0.0)
        states = np.searchsorted(np.asarray(self.edges, dtype=np.float64), xs, side="right").astype(np.int64)
        clipped = finite & ((xs < self.lo) | (xs > self.hi))
        if self.no_leader_state:
            nl = np.isnan(x)
            if no_leader is not None:
                nl = nl | np.asarray(no_leader, dtype=bool)
            states = np.where(nl, self.no_leader_index, states)
            clipped = clipped & ~nl
        states = np.where(finite | (self.no_leader_state & np.isnan(x)), states, 0)
        return states, clipped


def quantile_edges(values: FloatArray, n_bins: int) -> tuple[float, ...]:
    """Equal-frequency interior cut points of the finite ``values`` (duplicates merged)."""
    if n_bins < 1:
        raise ConfigError(f"number of bins must be >= 1, got {n_bins}")
    x = np.asarray(values, dtype=np.float64)
    x = x[np.isfinite(x)]
    if x.size == 0 or n_bins == 1:
        return ()
    qs = np.quantile(x, np.arange(1, n_bins) / n_bins)
    edges = np.unique(qs)
    # a cut at the minimum would leave the first bin empty
    edges = edges[edges > x.min()]
    return tuple(float(e) for e in edges)


def fit_bins(name: str, values: FloatArray, n_bins: int, no_leader_state: bool = False) -> VariableBins:
    """Quantile bins of one variable from its training values."""
    x = np.asarray(values, dtype=np.float64)
    fin = x[np.isfinite(x)]
    lo = float(fin.min()) if fin.size else 0.0
    hi = float(fin.max()) if fin.size else 0.0
    return VariableBins(name, quantile_edges(fin, n_bins), lo, hi, no_leader_state)
