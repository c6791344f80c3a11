"""The compiled posterior equals pgmpy's exact inference on every evidence combination."""

from __future__ import annotations

import itertools
import warnings

import numpy as np
from intention_fixtures import trained_model

from yieldpred_ros.core.intention.evidence import INTENTION


def test_compiled_posterior_equals_variable_elimination_on_every_combination() -> None:
    from pgmpy.inference import VariableElimination

    model = trained_model()
    net = model.network
    bins = (*net.causal, *net.diagnostic)
    combos = np.array(list(itertools.product(*(range(b.n_states) for b in bins))), dtype=np.int64)
    assert combos.shape[0] == int(np.prod([b.n_states for b in bins]))
    n_ce = len(net.causal)
    fast = net.posterior_from_states(list(combos[:, :n_ce].T), list(combos[:, n_ce:].T))
    bn = model.to_pgmpy()
    ve = VariableElimination(bn)
    ref = np.empty_like(fast)
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")
        for k, row in enumerate(combos):
            q = ve.query(
                [INTENTION],
                evidence={b.name: int(s) for b, s in zip(bins, row, strict=True)},
                show_progress=False,
            )
            ref[k, 0] = q.get_value(**{INTENTION: "pass"})
            ref[k, 1] = q.get_value(**{INTENTION: "stop"})
    np.testing.assert_allclose(fast, ref, rtol=0, atol=1e-9)
    # the check is not vacuous: posteriors actually vary across the combinations
    assert fast[:, 0].min() < 0.1 and fast[:, 0].max() > 0.9
