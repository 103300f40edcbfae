"""The log-linear correspondence model: weights, scoring, the training objective, and the model file.

Each correspondence variable phi for (phrase, candidate) has

    p(phi = 1 | phrase, candidate, children, context, world) = sigmoid(sum_{l in L, q in Q} W[l, q])

where L are the phrase's linguistic features and Q the candidate's symbol-side
features (both binary): a log-linear model over the cross product, with one
weight per (l, q) pair. Scoring a phrase costs one row sum ``m = W[L].sum(0)``
and then one gather per candidate, so no per-feature objects exist in the
inner loop.

Training maximizes the L2-regularized conditional log-likelihood of the true
and false correspondences with L-BFGS (:mod:`lang2ltl.train`); the objective
and its gradient are computed in bulk with sparse matrices, grouping the
candidates of each phrase so that ``L @ W`` is formed once per phrase.

The model file is JSON (README, "Model file"): feature vocabularies, the
nonzero weights as index triplets, the learned lexical anchors, and metadata.
"""
from __future__ import annotations

import json
import math
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any, Sequence

import numpy as np
import scipy.sparse as sp

from .errors import BadInput

FORMAT = "lang2ltl-dcg-model"
VERSION = 1
#: Count buckets of the cardinality factor: a phrase grounds to 0, 1, 2, or 3 or more symbols.
COUNT_BUCKETS = 4


def grouped_row_sums(row: np.ndarray, index_lists: Sequence[Sequence[int]]) -> np.ndarray:
    """``[row[ix].sum() for ix in index_lists]``, bit-identical (each sum in list order), with one gather
    and one numpy reduction per list length: numpy sums a row of a 2-D block exactly as the same 1-D slice."""
    out = np.zeros(len(index_lists))
    by_len: dict[int, tuple[list[int], list[int]]] = {}
    for k, ix in enumerate(index_lists):
        if ix:
            ks, flat = by_len.setdefault(len(ix), ([], []))
            ks.append(k)
            flat.extend(ix)
    if not by_len:
        return out
    ks_all: list[int] = []
    flat_all: list[int] = []
    for ks, flat in by_len.values():
        ks_all += ks
        flat_all += flat
    vals = row[flat_all]
    parts = []
    pos = 0
    for n, (ks, _) in by_len.items():
        end = pos + len(ks) * n
        parts.append(np.add.reduce(vals[pos:end].reshape(len(ks), n), axis=1))
        pos = end
    out[ks_all] = parts[0] if len(parts) == 1 else np.concatenate(parts)
    return out


@dataclass
class Model:
    """Weights over (linguistic feature, symbol feature) pairs, plus the learned lexicon anchors."""

    ling: dict[str, int]
    sym: dict[str, int]
    W: np.ndarray
    anchors: dict[str, frozenset[str]] = field(default_factory=dict)
    rule_W: np.ndarray | None = None
    rule_sym: dict[str, int] = field(default_factory=dict)
    #: (ling features x COUNT_BUCKETS): a multinomial over how many symbols a phrase grounds to.
    count_W: np.ndarray | None = None
    meta: dict[str, Any] = field(default_factory=dict)

    @classmethod
    def empty(cls) -> "Model":
        return cls({"bias": 0}, {}, np.zeros((1, 0)))

    def zeroed(self) -> "Model":
        """The same feature space with all weights zero (the untrained baseline)."""
        return Model(self.ling, self.sym, np.zeros_like(self.W), self.anchors,
                     None if self.rule_W is None else np.zeros_like(self.rule_W), self.rule_sym,
                     None if self.count_W is None else np.zeros_like(self.count_W), dict(self.meta))

    # -------------------------------------------------------------- scoring
    def ling_ids(self, feats: Sequence[str]) -> np.ndarray:
        return np.fromiter((self.ling[f] for f in feats if f in self.ling), dtype=np.int64)

    def phrase_row(self, ling_ids: np.ndarray) -> np.ndarray:
        """``m = W[L].sum(0)``: the phrase's contribution to every symbol feature."""
        if ling_ids.size == 0:
            return np.zeros(self.W.shape[1])
        return self.W[ling_ids].sum(axis=0)

    def logits(self, row: np.ndarray, cand_feats: Sequence[Sequence[str]]) -> np.ndarray:
        if not cand_feats:
            return np.zeros(0)
        get = self.sym.get
        return grouped_row_sums(row, [[i for i in map(get, feats) if i is not None] for feats in cand_feats])

    def count_logprobs(self, ling_ids: np.ndarray) -> np.ndarray:
        """log pi(k | phrase) for k in 0, 1, 2, 3+ (uniform when there is no count model)."""
        if self.count_W is None or self.count_W.size == 0:
            return np.full(COUNT_BUCKETS, -math.log(COUNT_BUCKETS))
        z = self.count_W[ling_ids].sum(axis=0) if ling_ids.size else np.zeros(COUNT_BUCKETS)
        z = z - z.max()
        return z - math.log(np.exp(z).sum())

    def rule_logits(self, ling_ids: np.ndarray, rule_feats: Sequence[Sequence[str]]) -> np.ndarray:
        if self.rule_W is None or self.rule_W.size == 0:
            return np.zeros(len(rule_feats))
        row = self.rule_W[ling_ids].sum(axis=0) if ling_ids.size else np.zeros(self.rule_W.shape[1])
        return np.array([sum(row[self.rule_sym[f]] for f in feats if f in self.rule_sym) for feats in rule_feats])

    # -------------------------------------------------------------- file
    def to_json(self) -> dict[str, Any]:
        def triplets(W: np.ndarray | None, eps: float = 1e-4) -> dict[str, list]:
            if W is None or W.size == 0:
                return {"shape": [0, 0], "i": [], "j": [], "v": []}
            i, j = np.nonzero(np.abs(W) > eps)
            return {"shape": list(W.shape), "i": i.tolist(), "j": j.tolist(),
                    "v": [round(float(x), 5) for x in W[i, j]]}
        return {"format": FORMAT, "version": VERSION, "meta": self.meta,
                "ling": _by_index(self.ling), "sym": _by_index(self.sym), "weights": triplets(self.W),
                "rule_sym": _by_index(self.rule_sym), "rule_weights": triplets(self.rule_W),
                "count_weights": triplets(self.count_W),
                "anchors": {k: sorted(v) for k, v in sorted(self.anchors.items())}}

    @classmethod
    def from_json(cls, d: Any, source: str = "<model>") -> "Model":
        if not isinstance(d, dict) or d.get("format") != FORMAT:
            raise BadInput(f"{source}: not a lang2ltl model file")
        if d.get("version") != VERSION:
            raise BadInput(f"{source}: model version {d.get('version')} is not supported (expected {VERSION})")

        def dense(t: dict, rows: int, cols: int) -> np.ndarray:
            W = np.zeros((rows, cols))
            if t["i"]:
                W[np.asarray(t["i"]), np.asarray(t["j"])] = np.asarray(t["v"])
            return W
        ling = {f: i for i, f in enumerate(d["ling"])}
        sym = {f: i for i, f in enumerate(d["sym"])}
        rule_sym = {f: i for i, f in enumerate(d.get("rule_sym", []))}
        rw = d.get("rule_weights")
        cw = d.get("count_weights")
        return cls(ling, sym, dense(d["weights"], len(ling), len(sym)),
                   {k: frozenset(v) for k, v in d.get("anchors", {}).items()},
                   dense(rw, len(ling), len(rule_sym)) if rw and rule_sym else None, rule_sym,
                   dense(cw, len(ling), COUNT_BUCKETS) if cw and cw.get("shape", [0])[0] else None,
                   d.get("meta", {}))

    def save(self, path: str | Path) -> None:
        from .io import atomic_write_text
        atomic_write_text(path, json.dumps(self.to_json(), separators=(",", ":")) + "\n")

    @classmethod
    def load(cls, path: str | Path) -> "Model":
        from .io import load_json_file
        return cls.from_json(load_json_file(path, "model file", limit=200_000_000), str(path))


def _by_index(index: dict[str, int]) -> list[str]:
    out = [""] * len(index)
    for f, i in index.items():
        out[i] = f
    return out


# --------------------------------------------------------------------------- the objective
@dataclass
class Dataset:
    """Training correspondences in bulk form.

    ``L`` is (phrases x ling features), ``Q`` is (candidates x symbol features),
    ``phrase`` maps each candidate row to its phrase row, ``y`` are the labels
    (1 for a true correspondence) and ``weight`` the example weights (negatives
    that were subsampled at rate r weigh 1/r, so the objective stays unbiased).
    """

    L: sp.csr_matrix
    Q: sp.csr_matrix
    phrase: np.ndarray
    y: np.ndarray
    weight: np.ndarray

    def __post_init__(self) -> None:
        Q = self.Q
        self.rows = np.repeat(np.arange(Q.shape[0]), np.diff(Q.indptr))      # candidate of each nonzero
        self.nz_phrase = self.phrase[self.rows]                               # phrase of each nonzero
        n_ph, n_c = self.L.shape[0], Q.shape[0]
        self.P = sp.csr_matrix((np.ones(n_c), (self.phrase, np.arange(n_c))), shape=(n_ph, n_c))
        self.LT = self.L.T.tocsr()
        # Many phrases have the same linguistic features ("it", "then", a phrase and its round-2 copy):
        # L @ W is formed once per distinct row of L, and the gradient sums into those rows.
        L = self.L.tocsr()
        L.sort_indices()
        distinct: dict[bytes, int] = {}
        self.distinct_of = np.fromiter(
            (distinct.setdefault(L.indices[L.indptr[i]:L.indptr[i + 1]].tobytes(), len(distinct))
             for i in range(n_ph)), dtype=np.int64, count=n_ph)
        first = np.zeros(len(distinct), dtype=np.int64)
        first[self.distinct_of[::-1]] = np.arange(n_ph)[::-1]
        self.Lu = L[first]
        self.LuT = self.Lu.T.tocsr()
        # Each nonzero of Q reads one cell (distinct phrase row, symbol feature) of Lu @ W; the gradient
        # sums back into the distinct cells, a fixed sparsity pattern computed once, not in every evaluation.
        n_q = Q.shape[1]
        self.cell = (self.distinct_of[self.nz_phrase] * n_q + Q.indices).astype(np.int64)
        # np.unique's sorted cells and inverse, by marking the cells (linear, not a sort of every nonzero)
        seen = np.zeros(len(distinct) * n_q, dtype=bool)
        seen[self.cell] = True
        cells = np.flatnonzero(seen)
        self.cell_of_nz = (np.cumsum(seen) - 1)[self.cell]
        self.cell_rows, self.cell_cols = cells // n_q, cells % n_q

    @property
    def shape(self) -> tuple[int, int]:
        return self.L.shape[1], self.Q.shape[1]


def objective(theta: np.ndarray, data: Dataset, l2: float) -> tuple[float, np.ndarray]:
    """Negative L2-regularized conditional log-likelihood and its gradient (flattened W)."""
    nl, nq = data.shape
    W = theta.reshape(nl, nq)
    M = np.asarray(data.Lu @ W)                          # distinct phrase rows x sym: L @ W once per row
    z = np.bincount(data.rows, weights=M.ravel().take(data.cell), minlength=data.Q.shape[0])
    s = np.where(data.y > 0, z, -z)
    value = float(np.dot(data.weight, np.logaddexp(0.0, -s))) + 0.5 * l2 * float(np.dot(theta, theta))
    r = data.weight * (0.5 * (1.0 + np.tanh(0.5 * z)) - data.y)  # d(-log-likelihood)/dz
    # gradient: sum_i r_i L[phrase_i]^T Q_i = L^T A, with A[phrase, q] = sum of r over that phrase's candidates
    a = np.bincount(data.cell_of_nz, weights=r[data.rows], minlength=len(data.cell_rows))
    A = sp.csr_matrix((a, (data.cell_rows, data.cell_cols)), shape=(data.Lu.shape[0], nq))
    grad = np.asarray((data.LuT @ A).todense()).ravel() + l2 * theta
    return value, grad


class ActiveObjective:
    """:func:`objective` over the active (l, q) pairs only, bit-identical in value and gradient, about
    three times faster: the cells of ``Lu @ W`` the candidates read are one fixed sparse matrix times
    the active weights (the dense ``Lu @ W`` and ``Lu.T @ A`` are never formed), and each candidate's
    logit is a fixed sparse sum of cells. Every sum runs over the same terms in the same order as in
    :func:`objective` (skipping only weights that are zero), so L-BFGS takes the same steps."""

    def __init__(self, data: Dataset, flat: np.ndarray) -> None:
        nl, nq = data.shape
        self.data, self.flat = data, flat
        ix = np.int32 if max(nl * nq, data.Lu.nnz * nq) < 2 ** 31 else np.int64   # halves the big temporaries
        active = np.full(nl * nq, -1, dtype=ix)
        active[flat] = np.arange(len(flat), dtype=ix)
        n_cells, n_c = len(data.cell_rows), data.Q.shape[0]
        # cells x active pairs: cell (i, q) sums W[j, q] over the ling features j of distinct row i, in order
        Lu = data.Lu
        lens = np.diff(Lu.indptr).astype(ix)[data.cell_rows]
        ends = np.cumsum(lens, dtype=np.int64)
        pos = np.repeat((Lu.indptr[data.cell_rows] - (ends - lens)).astype(ix), lens)
        pos += np.arange(len(pos), dtype=ix)
        key = Lu.indices[pos].astype(ix) * nq
        key += np.repeat(data.cell_cols.astype(ix), lens)
        pair = active[key]
        ends -= np.searchsorted(np.flatnonzero(pair < 0), ends)   # pairs that are not parameters drop out
        self.S = _ones_csr(pair[pair >= 0], np.concatenate(([0], ends)), (n_cells, len(flat)))
        # candidates x cells: a candidate's logit sums its symbol features' cells, in Q's order
        self.C = _ones_csr(data.cell_of_nz, data.Q.indptr, (n_c, n_cells))
        self.full = np.zeros(nl * nq)   # the L2 term sums over the whole (mostly zero) W, as objective() does

    def __call__(self, theta: np.ndarray, l2: float) -> tuple[float, np.ndarray]:
        data = self.data
        z = self.C @ (self.S @ theta)
        s = np.where(data.y > 0, z, -z)
        self.full[self.flat] = theta
        value = float(np.dot(data.weight, np.logaddexp(0.0, -s))) + 0.5 * l2 * float(np.dot(self.full, self.full))
        r = data.weight * (0.5 * (1.0 + np.tanh(0.5 * z)) - data.y)
        # the transposes are CSC views: their products accumulate each output in increasing row order
        return value, self.S.T @ (self.C.T @ r) + l2 * theta


class ThreadedObjective:
    """:class:`ActiveObjective` with its work split over threads: the candidates and the cells in two
    blocks of equal nonzeros each, every block's sparse products and loss terms in its own thread
    (scipy's sparse products and numpy's large array operations release the GIL). The same value and
    gradient, summed in another order (equal to about 1e-15, not bit for bit)."""

    def __init__(self, base: ActiveObjective, workers: int) -> None:
        from concurrent.futures import ThreadPoolExecutor
        d = base.data
        self.flat = base.flat
        c_cuts, self.C = _row_blocks(base.C, workers)
        s_cuts, self.S = _row_blocks(base.S, workers)
        self.CT = [m.T for m in self.C]
        self.ST = [m.T for m in self.S]
        self.cells = list(zip(s_cuts, s_cuts[1:]))
        self.terms = [(d.y[a:b] > 0, d.y[a:b], d.weight[a:b]) for a, b in zip(c_cuts, c_cuts[1:])]
        self.pool = ThreadPoolExecutor(workers, thread_name_prefix="objective")

    def _loss(self, k: int, u: np.ndarray) -> tuple[float, np.ndarray]:
        z = self.C[k] @ u
        pos, y, w = self.terms[k]
        value = float(np.dot(w, np.logaddexp(0.0, -np.where(pos, z, -z))))
        return value, self.CT[k] @ (w * (0.5 * (1.0 + np.tanh(0.5 * z)) - y))

    def __call__(self, theta: np.ndarray, l2: float) -> tuple[float, np.ndarray]:
        run = self.pool.map
        u = np.concatenate(list(run(lambda S: S @ theta, self.S)))
        parts = list(run(self._loss, range(len(self.C)), [u] * len(self.C)))
        v = sum((g for _, g in parts[1:]), parts[0][1])
        grads = list(run(lambda k: self.ST[k] @ v[self.cells[k][0]:self.cells[k][1]], range(len(self.S))))
        value = sum(x for x, _ in parts) + 0.5 * l2 * float(np.dot(theta, theta))
        return value, sum(grads[1:], grads[0]) + l2 * theta

    def close(self) -> None:
        self.pool.shutdown()


def _row_blocks(M: sp.csr_matrix, parts: int) -> tuple[list[int], list[sp.csr_matrix]]:
    """``M`` cut into ``parts`` blocks of rows with about equal nonzeros, and the cut points."""
    cuts = [0] + [int(np.searchsorted(M.indptr, M.nnz * k / parts)) for k in range(1, parts)] + [M.shape[0]]
    cuts = sorted(set(min(max(c, 0), M.shape[0]) for c in cuts))
    return cuts, [M[a:b] for a, b in zip(cuts, cuts[1:])]


def usable_cores() -> int:
    """The CPU cores this process may run on (its affinity where the system tells it)."""
    import os
    return len(os.sched_getaffinity(0)) if hasattr(os, "sched_getaffinity") else os.cpu_count() or 1


def objective_workers() -> int:
    """Threads for the training objective: two on a machine with two or more cores."""
    return min(THREADS, usable_cores())


#: At most this many threads share the objective (its products are memory-bound: more gain little).
THREADS = 2
#: Below this many candidate rows the objective runs in one thread (threads cost more than they save).
THREADED_MIN_ROWS = 50_000


def _ones_csr(indices: np.ndarray, indptr: np.ndarray, shape: tuple[int, int]) -> sp.csr_matrix:
    """A 0/1 CSR matrix with the given (not re-sorted) pattern, in 32-bit indices when they fit."""
    dt = np.int32 if max(len(indices), shape[1]) < 2 ** 31 else np.int64
    return sp.csr_matrix((np.ones(len(indices)), indices.astype(dt), indptr.astype(dt)), shape=shape)


#: Symbol features that describe the particular world (spatial facts, which colour, which arm): they may
#: only be weighed against words ("left" and leftmost, "red" and red), never alone or against syntax,
#: or the model learns that this corpus's worlds favour red cubes or front positions.
WORLD_ONLY = ("sp:", "oc=", "arm=")
#: Linguistic features that carry no words.
STRUCTURAL = ("bias", "t=", "dep=", "hp=", "ct=", "root", "sent0", "num=", "first_in_sentence", "p=", "n:")
#: Linguistic features for the cardinality factor only (how many verbs, conjuncts, destination PPs a
#: phrase spans): they say how many symbols a phrase grounds to, not which, so they get no weights in W.
COUNT_ONLY = ("n:",)


def allowed_pair(ling: str, sym: str) -> bool:
    """Whether weight W[ling, sym] is a parameter (world facts cross only with words; count-only
    features cross with nothing)."""
    return not (ling.startswith(COUNT_ONLY) or (sym.startswith(WORLD_ONLY) and ling.startswith(STRUCTURAL)))


def active_pairs(data: Dataset, ling_names: Sequence[str] | None = None,
                 sym_names: Sequence[str] | None = None) -> tuple[np.ndarray, np.ndarray]:
    """(ling, sym) index pairs that co-occur in some phrase's candidates: only these can move from zero."""
    ones = sp.csr_matrix((np.ones(len(data.rows)), data.Q.indices, data.Q.indptr), shape=data.Q.shape)
    G = (data.LT @ (data.P @ ones)).tocoo()
    rows, cols = G.row.astype(np.int64), G.col.astype(np.int64)
    if ling_names is not None and sym_names is not None:
        struct_l = np.array([n.startswith(STRUCTURAL) for n in ling_names])
        world_s = np.array([n.startswith(WORLD_ONLY) for n in sym_names])
        count_l = np.array([n.startswith(COUNT_ONLY) for n in ling_names])
        keep = ~(struct_l[rows] & world_s[cols]) & ~count_l[rows]
        rows, cols = rows[keep], cols[keep]
    return rows, cols


def minimize_lbfgs(fun, x0: np.ndarray, args: tuple = (), max_iter: int = 60, gtol: float = 1e-5,
                   ftol: float = 2.220446049250313e-09, memory: int = 10, max_ls: int = 20) -> dict[str, Any]:
    """Minimize ``fun(x, *args) -> (value, gradient)`` with limited-memory BFGS (Nocedal and Wright,
    *Numerical Optimization*, 2006, Algorithms 7.4 and 7.5) and the More-Thuente line search (MINPACK's
    dcsrch, as scipy ships it).

    It takes the steps scipy's L-BFGS-B takes without bounds (same initial step ``1/|g|``, then 1; same
    line-search tolerances 1e-3, 0.9, 0.1; same memory, update skip and stopping tests), so it stops at
    the same weights up to rounding. Why not call L-BFGS-B: on training's ~700,000 weights its bound
    bookkeeping costs about 30 ms a call, a quarter of the optimizer's time; here a step is a few vector
    operations. Returns ``x``, ``fun``, ``nit``, ``nfev``, ``success`` and ``message``."""
    from scipy.linalg.blas import daxpy as axpy
    from scipy.optimize._dcsrch import DCSRCH
    x = np.array(x0, dtype=float)
    f, g = fun(x, *args)
    nfev = 1
    S: list[np.ndarray] = []
    Y: list[np.ndarray] = []
    rho: list[float] = []
    message, success, it = "iteration limit reached", False, 0
    restarted = False
    while True:
        if np.max(np.abs(g)) <= gtol:
            message, success = "projected gradient below gtol", True
            break
        if it >= max_iter:
            break
        # search direction: the two-loop recursion, H0 = (s'y / y'y) I
        q = -g
        alpha = []
        for s_, y_, r_ in zip(reversed(S), reversed(Y), reversed(rho)):
            a = r_ * float(np.dot(s_, q))
            alpha.append(a)
            q = axpy(y_, q, a=-a)      # in place: q -= a y
        if S:
            q *= float(np.dot(S[-1], Y[-1])) / float(np.dot(Y[-1], Y[-1]))
        for (s_, y_, r_), a in zip(zip(S, Y, rho), reversed(alpha)):
            q = axpy(s_, q, a=a - r_ * float(np.dot(y_, q)))
        d = q
        dg = float(np.dot(d, g))
        if dg >= 0:   # not a descent direction (rounding): start the memory afresh
            S, Y, rho, d, dg = [], [], [], -g, -float(np.dot(g, g))
        cache: dict[float, tuple[float, np.ndarray]] = {}

        def at(step: float) -> tuple[float, np.ndarray]:
            nonlocal nfev
            out = cache.get(step)
            if out is None:
                out = cache[step] = fun(x + step * d, *args)
                nfev += 1
            return out
        step0 = min(1.0 / float(np.linalg.norm(d)), 1e10) if it == 0 else 1.0
        search = DCSRCH(lambda t: at(t)[0], lambda t: float(np.dot(at(t)[1], d)), 1e-3, 0.9, 0.1, 0.0, 1e10)
        step, _, _, task = search(step0, phi0=f, derphi0=dg, maxiter=max_ls)
        if step is None or task[:4] != b"CONV" and task[:4] != b"WARN":
            if restarted or not S:
                message = "line search failed"
                break
            S, Y, rho, restarted = [], [], [], True
            continue
        restarted = False
        f_new, g_new = at(step)
        s_vec, y_vec = step * d, g_new - g
        sy, yy = float(np.dot(s_vec, y_vec)), float(np.dot(y_vec, y_vec))
        if sy > np.finfo(float).eps * yy:
            S.append(s_vec)
            Y.append(y_vec)
            rho.append(1.0 / sy)
            if len(S) > memory:
                del S[0], Y[0], rho[0]
        x = x + s_vec
        it += 1
        f_old, f, g = f, f_new, g_new
        if (f_old - f) / max(abs(f_old), abs(f), 1.0) <= ftol:
            message, success = "relative reduction below ftol", True
            break
    return {"x": x, "fun": float(f), "nit": it, "nfev": nfev, "success": success, "message": message}


def train_weights(data: Dataset, l2: float = 1.0, max_iter: int = 300, tol: float = 1e-5,
                  init: np.ndarray | None = None, names: tuple[Sequence[str], Sequence[str]] | None = None,
                  threads: int | None = None) -> tuple[np.ndarray, dict[str, Any]]:
    """L-BFGS (:func:`minimize_lbfgs`) on the objective, over the weights that can be nonzero; returns W
    and statistics.

    Weights of (l, q) pairs that never co-occur get a zero gradient and stay at
    zero under L2, so the optimizer only sees the active pairs: the same optimum,
    with a parameter vector about a quarter of the size (:class:`ActiveObjective`). A large dataset's
    objective runs in ``threads`` threads (default :func:`objective_workers`; :class:`ThreadedObjective`).
    """
    nl, nq = data.shape
    rows, cols = active_pairs(data, *(names or (None, None)))
    flat = rows * nq + cols
    x0 = np.zeros(len(flat)) if init is None else init.ravel()[flat]
    fun = ActiveObjective(data, flat)
    workers = objective_workers() if threads is None else threads
    if workers > 1 and data.Q.shape[0] >= THREADED_MIN_ROWS:
        fun = ThreadedObjective(fun, workers)
    try:
        res = minimize_lbfgs(fun, x0, args=(l2,), max_iter=max_iter, gtol=tol, memory=10)
    finally:
        if isinstance(fun, ThreadedObjective):
            fun.close()
    W = np.zeros(nl * nq)
    W[flat] = res["x"]
    stats = {"iterations": res["nit"], "evaluations": res["nfev"], "objective": res["fun"],
             "parameters": int(len(flat)), "converged": res["success"], "message": res["message"]}
    return W.reshape(nl, nq), stats


def train_counts(L: sp.csr_matrix, counts: np.ndarray, l2: float = 1.0, max_iter: int = 200) -> np.ndarray:
    """Multinomial logistic regression of the count bucket on the phrase's linguistic features."""
    n, nl = L.shape
    Y = np.zeros((n, COUNT_BUCKETS))
    Y[np.arange(n), np.minimum(counts, COUNT_BUCKETS - 1)] = 1.0
    LT = L.T.tocsr()

    def f(theta: np.ndarray) -> tuple[float, np.ndarray]:
        W = theta.reshape(nl, COUNT_BUCKETS)
        Z = np.asarray(L @ W)
        Z = Z - Z.max(axis=1, keepdims=True)
        logp = Z - np.log(np.exp(Z).sum(axis=1, keepdims=True))
        value = -float((Y * logp).sum()) + 0.5 * l2 * float(theta @ theta)
        G = np.asarray(LT @ (np.exp(logp) - Y))
        return value, G.ravel() + l2 * theta

    return minimize_lbfgs(f, np.zeros(nl * COUNT_BUCKETS), max_iter=max_iter)["x"].reshape(nl, COUNT_BUCKETS)


def sigmoid(z: np.ndarray) -> np.ndarray:
    return 0.5 * (1.0 + np.tanh(0.5 * z))


def log_sigmoid(z: float) -> float:
    return -math.log1p(math.exp(-z)) if z > 0 else z - math.log1p(math.exp(z))
