"""Checkers for the notebooks' exercises: one place for all of them.

Each checker takes the student's answer, computes the right answer itself (from the
package, never from a stored number), prints one line, ``Correct`` or
``Not yet: <hint>``, and returns True or False.  It never prints the answer.  An
exercise left as given (``...``, ``None`` or ``"?"``, or a function that still
returns ``...``) gets ``Not yet: not answered yet ...`` rather than an error, so the
stored notebooks run top to bottom.

Worked solutions are in ``notebooks/solutions/`` (one file per notebook); the tests
run each solution through its checker and feed each checker typical wrong answers.

    notebook 00: check_config_diff, check_history_branch_params
    notebook 01: check_b_returns, check_decimals_for_order
    notebook 02: check_window_rule, check_newton_weights
    notebook 03: check_conv_shape, check_encoder_params
    notebook 04: check_lap_priority, check_lap_huber
    notebook 05: check_bootstrap_ci, check_welch_ci
    notebook 06: check_lstm_branch_params, check_entropy_direction
    notebook 07: check_task_values, check_running_hours, check_stacked_linear
"""
from __future__ import annotations

import dataclasses
import math
from typing import Callable

import numpy as np

__all__ = [
    "check_config_diff", "check_history_branch_params",
    "check_b_returns", "check_decimals_for_order", "B_RETURN_WEIGHTS", "DECIMALS_ORDER",
    "check_window_rule", "check_newton_weights",
    "check_conv_shape", "check_encoder_params",
    "check_lap_priority", "check_lap_huber",
    "check_bootstrap_ci", "check_welch_ci",
    "check_lstm_branch_params", "check_entropy_direction", "ENTROPY_CASES",
    "check_task_values", "check_running_hours", "check_stacked_linear",
    "CHECKERS",
]


# ------------------------------------------------------------------ the verdicts
def correct(detail: str = "") -> bool:
    print("Correct" + (f" ({detail})" if detail else ""))
    return True


def not_yet(hint: str) -> bool:
    print(f"Not yet: {hint}")
    return False


def unanswered(x) -> bool:
    """True for an answer that is still the skeleton's placeholder."""
    if x is None or x is Ellipsis:
        return True
    if isinstance(x, str) and x.strip() in ("", "?", "...", "TODO"):
        return True
    if isinstance(x, dict) and x and all(unanswered(v) for v in x.values()):
        return True
    if isinstance(x, (list, tuple)) and x and all(unanswered(v) for v in x):
        return True
    return False


NOT_ANSWERED = "not answered yet: replace each ... (or '?') in the exercise cell by your answer and run both cells"


class _Raised(Exception):
    """The student's function raised or returned the placeholder; carries the message to print."""


def _call(fn: Callable, *args, **kwargs):
    if not callable(fn):
        raise _Raised(f"expected a function (def ...), got {type(fn).__name__}")
    try:
        out = fn(*args, **kwargs)
    except Exception as e:                                                          # noqa: BLE001
        raise _Raised(f"your function raised {type(e).__name__}: {e}") from None
    if unanswered(out):
        raise _Raised(NOT_ANSWERED)
    return out


def _as_int(x):
    try:
        if isinstance(x, bool):
            return None
        f = float(x)
    except (TypeError, ValueError):
        return None
    return int(round(f)) if math.isfinite(f) and abs(f - round(f)) < 1e-9 else None


def _n_params(module) -> int:
    return sum(p.numel() for p in module.parameters())


# =============================================================== notebook 00
def check_config_diff(answer) -> bool:
    """Notebook 00, exercise A: the Config fields whose values differ between
    make_config("ha3c", env_id="Hopper-v4") and make_config("td7", env_id="Hopper-v4")."""
    from .config import Config, make_config
    if unanswered(answer):
        return not_yet(NOT_ANSWERED)
    names = {f.name for f in dataclasses.fields(Config)}
    a, b = make_config("ha3c", env_id="Hopper-v4"), make_config("td7", env_id="Hopper-v4")
    truth = {n for n in names if getattr(a, n) != getattr(b, n)}
    if isinstance(answer, str):
        answer = {answer}
    try:
        answer = {str(x).strip() for x in answer}
    except TypeError:
        return not_yet("the answer should be a set (or list) of field names, e.g. {'batch_size'}")
    unknown = answer - names
    if unknown:
        return not_yet(f"{len(unknown)} name(s) not a Config field; check the spelling (glossary, section 5)")
    right, wrong, missing = answer & truth, answer - truth, truth - answer
    if not wrong and not missing:
        return correct(f"all {len(truth)} fields")
    plain_a, plain_b = make_config("ha3c"), make_config("td7")
    from_env = {n for n in truth if getattr(plain_a, n) == getattr(plain_b, n)}     # differ only on Hopper
    hints = [f"{len(right)} right, {len(missing)} missing, {len(wrong)} with the same value in both presets"]
    if wrong:
        hints.append("a field counts only if its value differs; compare your names with the table in section 6")
    if missing - from_env:
        hints.append("some fields of the table in section 6 are missing")
    if missing & from_env:
        hints.append("the table in section 6 has no env id; on Hopper one more value depends on the preset's "
                     "family (docs/decisions.md D4)")
    return not_yet("; ".join(hints))


def _branch_cases(kind: str):
    """(d, size, N, true count) for Hopper (via parameter_counts) and four other sizes."""
    from .agent import parameter_counts
    from .config import Config
    from .model_io import make_agent
    from .nets import CNNHistory, LSTMHistory
    preset, cls, field_ = ("ha3c", CNNHistory, "conv_channels") if kind == "cnn" else ("ha3c_lstm", LSTMHistory,
                                                                                      "lstm_hidden")
    hopper = parameter_counts(make_agent("Hopper-v4", preset, hidden_dim=32, zs_dim=16, device="cpu"))
    cases = [(11, 64, 8, hopper["f: history branch"])]
    cases += [(d, m, N, _n_params(cls(d, Config(**{field_: m, "N": N}))))
              for d, m, N in ((17, 64, 8), (376, 64, 8), (11, 16, 4), (5, 8, 3))]
    return cases


def _branch_param_round(fn, kind: str, width: str):
    """The part the parameter-count checkers share: fn(d, <width>=m, N=N) on every size of
    _branch_cases(kind).  Returns the verdict (a bool, already printed) when there is nothing
    left to diagnose, else (cases, answers, which were right, a head line for the hint)."""
    cases = _branch_cases(kind)
    try:
        got = [_as_int(_call(fn, d, **{width: m}, N=N)) for d, m, N, _ in cases]
    except _Raised as e:
        return not_yet(str(e))
    if got == [0] * len(cases):
        return not_yet(NOT_ANSWERED)
    ok = [g == truth for g, (*_, truth) in zip(got, cases)]
    if all(ok):
        return correct(f"right on Hopper and on {len(cases) - 1} other sizes")
    return cases, got, ok, f"right on {sum(ok)} of {len(cases)} sizes" + (" (Hopper included)" if ok[0] else "")


def check_history_branch_params(fn) -> bool:
    """Notebook 00, exercise B: fn(d, C=64, N=8) = trainable parameters of the CNN history
    branch Conv2d(1 -> C, kernel (3, d)) + Linear(2C, N)."""
    r = _branch_param_round(fn, "cnn", "C")
    if isinstance(r, bool):
        return r
    cases, got, ok, head = r
    if ok[0]:
        hint = "right on Hopper but not at every size: write it in d, C and N (where does 128 come from?)"
    elif all(g == 3 * d * C + 2 * C * N for g, (d, C, N, _) in zip(got, cases)):
        hint = "count the biases too: one per Conv2d kernel and one per output of the Linear layer"
    elif all(g == 3 * d * C + C for g, (d, C, N, _) in zip(got, cases)):
        hint = "the Linear layer after the pooling has parameters too"
    else:
        hint = "Conv2d(in, out, kernel (h, w)) has out·in·h·w weights and out biases; Linear(i, o) has i·o + o"
    return not_yet(f"{head}; {hint}")


# =============================================================== notebook 01
B_RETURN_WEIGHTS = (1.62, 1.6181)      # exercise A: B's weight w for each prediction
B_RETURN_ORDER = 40
DECIMALS_ORDER = 30                    # exercise B: the sequence B must walk to its end


def _b_return(w: float, order: int) -> float:
    from .toys import fibonacci as fib
    return fib.play(fib.FibonacciEnv(order), np.array([w]), history=False)


def check_b_returns(answer: dict) -> bool:
    """Notebook 01, exercise A: {w: return of policy B with weight w on a 40-order sequence}
    for each w in B_RETURN_WEIGHTS, predicted from |w - phi| without playing."""
    if unanswered(answer):
        return not_yet(NOT_ANSWERED)
    if not isinstance(answer, dict) or set(answer) != set(B_RETURN_WEIGHTS):
        return not_yet(f"the answer should be a dict with one entry per weight, keys {list(B_RETURN_WEIGHTS)}")
    hints = []
    for w in B_RETURN_WEIGHTS:
        truth, given = int(_b_return(w, B_RETURN_ORDER)), answer[w]
        if unanswered(given):
            hints.append(f"w = {w}: not answered yet")
            continue
        g = _as_int(given)
        if g is None:
            hints.append(f"w = {w}: a return is a whole number of moves")
        elif g == truth:
            continue
        elif abs(g - truth) == 1:
            hints.append(f"w = {w}: off by one; the return counts right guesses, and B starts on l_1 = 1, "
                         "whose right guess is l_2 = 2")
        elif g > truth:
            hints.append(f"w = {w}: too far; B stops at the first item l with |w·l - l'| >= 1/2 "
                         "and repeats that wrong guess until the time limit")
        else:
            hints.append(f"w = {w}: not far enough; B is still right while |w - phi|·l < 1/2, "
                         "check each item l of the sequence")
    if hints:
        return not_yet("; ".join(hints))
    return correct(f"both weights, on a {B_RETURN_ORDER}-order sequence")


def check_decimals_for_order(answer) -> bool:
    """Notebook 01, exercise B: the smallest number of decimals p such that B with
    w = round(phi, p) walks the DECIMALS_ORDER-order sequence to its end."""
    from .toys import fibonacci as fib
    if unanswered(answer):
        return not_yet(NOT_ANSWERED)
    p = _as_int(answer)
    if p is None or p < 0:
        return not_yet("answer with a whole number of decimal places, 0 or more")
    truth = next(q for q in range(17) if fib.walks(np.array([round(fib.PHI, q)]), False, DECIMALS_ORDER))
    if p == truth:
        return correct(f"the fewest decimals that walk a {DECIMALS_ORDER}-order sequence")
    if p > truth:
        return not_yet("that many decimals walk the sequence, but fewer are enough: rounding phi to p decimals "
                       "can land much closer to phi than 5·10^-(p+1); compute |round(phi, p) - phi| for each p")
    return not_yet(f"with {p} decimals B fails before the end; its last guess is made at l_{DECIMALS_ORDER - 1}, "
                   "so it needs |w - phi|·l < 1/2 there (fib.fibonacci gives the items)")


# =============================================================== notebook 02
def _tribonacci(start, n):
    s = list(start)
    while len(s) < n:
        s.append(s[-1] + s[-2] + s[-3])
    return np.array(s, dtype=np.float64)


def _smallest_exact_window(seq_fn, max_k: int = 6) -> int:
    """The smallest k such that a linear map (no bias) of the last k items predicts the next exactly."""
    seqs = [seq_fn(start) for start in ((1, 1, 2), (0, 0, 1), (2, -1, 3), (1, 4, 1))]
    for k in range(1, max_k + 1):
        X = np.concatenate([np.stack([s[t - k + 1: t + 1] for t in range(k - 1, len(s) - 1)]) for s in seqs])
        y = np.concatenate([s[k:] for s in seqs])
        w, *_ = np.linalg.lstsq(X, y, rcond=None)
        if np.abs(X @ w - y).max() < 1e-6 * np.abs(y).max():
            return k
    raise RuntimeError("no window up to max_k is exact")


def check_window_rule(k, weights) -> bool:
    """Notebook 02, exercise A: s_{t+1} = s_t + s_{t-1} + s_{t-2}.  k: the smallest window
    s_{k,t} (the last k states, s_t included) from which a linear policy predicts s_{t+1}
    exactly; weights: that policy's weights on the window, oldest state first."""
    if unanswered(k):
        return not_yet(NOT_ANSWERED)
    truth_k = _smallest_exact_window(lambda st: _tribonacci(st, 14))
    kk = _as_int(k)
    if kk is None or kk < 1:
        return not_yet("k is a whole number of states, 1 or more")
    if kk < truth_k:
        return not_yet(f"a window of {kk} state(s) holds s_t" + (" and s_{t-1}" if kk == 2 else "") +
                       "; which states does the rule read?")
    if kk > truth_k:
        return not_yet("that window works, but it is not the smallest: a weight of 0 on the oldest state "
                       "means that state is not needed")
    if unanswered(weights):
        return not_yet("k is right; now give the weights on the window, oldest state first")
    try:
        w = np.asarray(weights, dtype=np.float64).reshape(-1)
    except (TypeError, ValueError):
        return not_yet("weights should be a list of numbers, one per state in the window")
    if len(w) != truth_k:
        return not_yet(f"one weight per state in the window: your k asks for {truth_k}, you gave {len(w)}")
    errors = []
    for start in ((1, 1, 2), (3, -2, 5), (0.5, 0.25, 1.0)):
        s = _tribonacci(start, 12)
        X = np.stack([s[t - truth_k + 1: t + 1] for t in range(truth_k - 1, len(s) - 1)])
        errors.append(np.abs(X @ w - s[truth_k:]).max())
    if max(errors) < 1e-9:
        return correct("the smallest window, and weights that predict every next item exactly")
    return not_yet("k is right, but those weights do not reproduce the sequence: the rule adds the last three "
                   "states, each once")


def check_newton_weights(w_prev, w_now) -> bool:
    """Notebook 02, exercise B: the linear predictor v_{t+1} = w_prev * v_{t-1} + w_now * v_t
    that is exact in the Newton MDP for t >= 1 (the force is constant within an episode)."""
    from .toys import newton
    if unanswered(w_prev) or unanswered(w_now):
        return not_yet(NOT_ANSWERED)
    try:
        a, b = float(w_prev), float(w_now)
    except (TypeError, ValueError):
        return not_yet("w_prev and w_now are two numbers")
    data = newton.collect(200, seed=7)
    v_prev, v_now = data["s_prev"][:, 1:3], data["s"][:, 1:3]
    err = np.abs(a * v_prev + b * v_now - data["v_next"]).max()
    if err < 1e-9:
        return correct("exact on 200 fresh transitions")
    if math.isclose(a, 2) and math.isclose(b, -1):
        return not_yet("swapped: w_now multiplies v_t, the newer velocity; which of the two should weigh more?")
    if math.isclose(a, 0) and math.isclose(b, 1):
        return not_yet("v_t alone misses the change of velocity; how much did the velocity change from t-1 to t?")
    return not_yet("within an episode the force is constant, so v_{t+1} - v_t = v_t - v_{t-1}; solve for v_{t+1}")


# =============================================================== notebook 03
_CONV_CASES = ((4, 6, 11, 64), (2, 12, 17, 64), (3, 4, 5, 8), (1, 24, 376, 16), (5, 9, 3, 7))


def check_conv_shape(fn) -> bool:
    """Notebook 03, exercise A: fn(B, k, d, C=64) = the shape of the history branch's Conv2d
    output, branch.conv(past.unsqueeze(1)), for a batch of B windows s_{k,t} of d-dim states."""
    import torch
    from .config import Config
    from .nets import CNNHistory
    truths, got = [], []
    for B, k, d, C in _CONV_CASES:
        branch = CNNHistory(d, Config(k=k, conv_channels=C))
        with torch.no_grad():
            truths.append(tuple(branch.conv(branch.past(torch.zeros(B, k, d)).unsqueeze(1)).shape))
    try:
        for B, k, d, C in _CONV_CASES:
            got.append(tuple(int(x) for x in _call(fn, B, k, d, C=C)))
    except _Raised as e:
        return not_yet(str(e))
    except (TypeError, ValueError):
        return not_yet("return the shape as a tuple of 4 whole numbers, (batch, channels, height, width)")
    if got == truths:
        return correct(f"all {len(truths)} sizes")
    if any(len(g) != 4 for g in got):
        return not_yet("Conv2d returns 4 axes: (batch, channels, height, width); the input was "
                       "past.unsqueeze(1), one channel")
    heights = [g[2] for g in got]
    if heights == [k - 2 for _, k, _, _ in _CONV_CASES]:
        return not_yet("the height is one too large: the branch sees the k-1 past states, not all k")
    if heights == [k - 1 for _, k, _, _ in _CONV_CASES]:
        return not_yet("a kernel of height 3 fits n - 3 + 1 positions into n rows (no padding)")
    if [g[3] for g in got] != [1] * len(got):
        return not_yet("the kernel spans the whole state (width d), so it fits one position across")
    if [g[1] for g in got] != [C for *_, C in _CONV_CASES]:
        return not_yet("there is one output channel per kernel, C of them")
    return not_yet("compare your shape with the walk-through above, then check it for other k and d")


_ENCODER_CASES = ((11, 6, 8, 64, 256, 256), (11, 12, 8, 64, 256, 256), (17, 6, 16, 64, 256, 256),
                  (376, 4, 8, 64, 256, 256), (5, 9, 3, 8, 32, 16))


def check_encoder_params(fn) -> bool:
    """Notebook 03, exercise B: fn(d, k, N, C=64, H=256, Z=256) = trainable parameters of the
    state encoder f with the CNN history branch (hidden width H, output size Z)."""
    from .config import Config
    from .nets import StateEncoder
    truths = [_n_params(StateEncoder(d, Config(history="cnn", k=k, N=N, conv_channels=C, hidden_dim=H, zs_dim=Z)))
              for d, k, N, C, H, Z in _ENCODER_CASES]
    try:
        got = [_as_int(_call(fn, d, k, N, C=C, H=H, Z=Z)) for d, k, N, C, H, Z in _ENCODER_CASES]
    except _Raised as e:
        return not_yet(str(e))
    if got == truths:
        return correct(f"all {len(truths)} sizes")
    if got[0] != got[1]:
        return not_yet("your count changes with k; the global max and mean pooling make f's size independent of k")
    rest = [t - g if g is not None else None for t, g in zip(truths, got)]
    branch = [3 * d * C + C + 2 * C * N + N for d, k, N, C, H, Z in _ENCODER_CASES]
    if rest == branch:
        return not_yet("add the history branch itself: Conv2d(1 -> C, kernel (3, d)) and Linear(2C, N)")
    if rest == [N * H for d, k, N, C, H, Z in _ENCODER_CASES]:
        return not_yet("the mixing layer reads the N history numbers beside the H current-state features")
    return not_yet("list the layers: the branch, Linear(d, H) for s_t, Linear(H + N, H) mixing, Linear(H, Z); "
                   "each Linear(i, o) has i·o + o parameters")


# =============================================================== notebook 04
def _td_cases(td=None):
    import torch
    g = torch.Generator().manual_seed(4)
    cases = [torch.rand(64, 2, generator=g) * 3, torch.rand(7, 2, generator=g) * 0.5,
             torch.tensor([[0.2, 2.5], [3.0, 0.1], [1.05, 1.2], [0.0, 0.0]])]
    if td is not None:
        cases.insert(0, td.detach().float())
    return cases


def check_lap_priority(fn, td=None) -> bool:
    """Notebook 04, exercise A: fn(td, min_priority, alpha) = LAP's priority per transition,
    td of shape (B, 2) holding |delta_1|, |delta_2|; compared with the agent's on the
    notebook's batch (when given) and on made-up batches."""
    import torch
    from .agent import lap_priority
    params = ((1.1, 0.25), (1.0, 0.4), (0.5, 1.0))
    ok, forms = True, {"mean": True, "min": True, "no_clamp": True, "no_pow": True, "pow_then_clamp": True}
    try:
        for t in _td_cases(td):
            for pm, alpha in params:
                got = torch.as_tensor(_call(fn, t.clone(), pm, alpha), dtype=torch.float32).reshape(-1)
                truth = lap_priority(t, pm, alpha)
                if got.shape != truth.shape:
                    return not_yet(f"one priority per transition: expected shape {tuple(truth.shape)}, got "
                                   f"{tuple(got.shape)}; reduce over the two heads (dim=1)")
                ok &= bool(torch.allclose(got, truth, atol=1e-5))
                for name, alt in (("mean", t.mean(1).clamp(min=pm).pow(alpha)),
                                  ("min", t.min(1)[0].clamp(min=pm).pow(alpha)),
                                  ("no_clamp", t.max(1)[0].pow(alpha)),
                                  ("no_pow", t.max(1)[0].clamp(min=pm)),
                                  ("pow_then_clamp", t.max(1)[0].pow(alpha).clamp(min=pm))):
                    forms[name] &= bool(torch.allclose(got, alt, atol=1e-5))
    except _Raised as e:
        return not_yet(str(e))
    if ok:
        return correct("equal to the agent's priorities on every batch")
    hint = {"mean": "LAP takes the larger of the two heads' errors, not their mean",
            "min": "LAP takes the larger of the two heads' errors",
            "no_clamp": "priorities are clamped below at P_m before the power",
            "no_pow": "the clamped error is raised to the power alpha",
            "pow_then_clamp": "clamp first, then raise to alpha: the floor is P_m^alpha, not P_m"}
    for name, matched in forms.items():
        if matched:
            return not_yet(hint[name])
    return not_yet("priority = max(|delta_1|, |delta_2|), clamped below at P_m, to the power alpha")


def check_lap_huber(fn, td=None) -> bool:
    """Notebook 04, exercise B: fn(td, threshold) = the LAP-Huber critic loss of a batch of
    |delta| (shape (B, 2)): per head 0.5 delta^2 below the threshold, threshold·|delta| above,
    summed over the heads and averaged over the batch."""
    import torch
    from .agent import lap_huber
    ok = True
    forms = {"mean_heads": True, "no_half": True, "mse": True, "smooth_l1": True}
    try:
        for t in _td_cases(td):
            for thr in (1.0, 1.1, 0.5):
                got = float(_call(fn, t.clone(), thr))
                truth = float(lap_huber(t, thr))
                ok &= math.isclose(got, truth, rel_tol=1e-4, abs_tol=1e-6)
                quad = t.abs() < thr
                alts = {"mean_heads": torch.where(quad, 0.5 * t**2, thr * t).mean(),
                        "no_half": torch.where(quad, t**2, thr * t).sum(1).mean(),
                        "mse": (t**2).sum(1).mean(),
                        "smooth_l1": torch.where(quad, 0.5 * t**2, thr * (t - 0.5 * thr)).sum(1).mean()}
                for name, alt in alts.items():
                    forms[name] &= math.isclose(got, float(alt), rel_tol=1e-4, abs_tol=1e-6)
    except _Raised as e:
        return not_yet(str(e))
    except (TypeError, ValueError):
        return not_yet("return the loss as one number (a 0-d tensor or a float)")
    if ok:
        return correct("equal to the agent's LAP-Huber loss on every batch and threshold")
    hint = {"mean_heads": "the loss sums the two heads and averages over the batch (a mean over both axes halves it)",
            "no_half": "the quadratic part is 0.5·delta^2",
            "mse": "LAP's loss is a Huber loss: linear above the threshold",
            "smooth_l1": "above the threshold this loss is threshold·|delta|, with no -0.5·threshold^2 offset "
                         "(TD7's LAP_huber, docs/decisions.md D3)"}
    for name, matched in forms.items():
        if matched:
            return not_yet(hint[name])
    return not_yet("per element: 0.5·delta^2 where delta < threshold, else threshold·delta; sum the heads, "
                   "average the batch")


# =============================================================== notebook 05
def _bootstrap_share(rewards, threshold, n_boot=20000, seed=12345):
    x = (np.asarray(rewards) > threshold).astype(np.float64)
    rng = np.random.default_rng(seed)
    shares = x[rng.integers(0, len(x), (n_boot, len(x)))].mean(1)
    return np.percentile(shares, [2.5, 97.5]), x.mean(), x.std(ddof=1) / np.sqrt(len(x))


def check_bootstrap_ci(fn, rewards=None, threshold=None) -> bool:
    """Notebook 05, exercise A: fn(rewards, threshold, n_boot=2000, seed=0) = (low, high), a 95%
    bootstrap interval for the share of states whose reward is above `threshold`, resampling
    the states with replacement.  Compared, within Monte-Carlo error, with the checker's own."""
    rng = np.random.default_rng(5)
    cases = [(rng.gamma(2.0, 1.0, 800), 3.0), (rng.normal(0, 1, 300), 1.0)]
    if rewards is not None:
        cases.insert(0, (np.asarray(rewards), float(threshold)))
    hints = set()
    try:
        for r, thr in cases:
            out = _call(fn, r.copy(), thr, n_boot=2000, seed=0)
            try:
                lo, hi = (float(v) for v in out)
            except (TypeError, ValueError):
                return not_yet("return two numbers, (low, high)")
            (t_lo, t_hi), share, se = _bootstrap_share(r, thr)
            tol = 0.3 * se
            if abs(lo - t_lo) <= tol and abs(hi - t_hi) <= tol:
                continue
            if hi - lo < 1e-12:
                hints.add("your interval has no width: draw each bootstrap sample with replacement "
                          "(rng.integers or rng.choice(..., replace=True)), as many draws as states")
            elif not lo <= share <= hi:
                hints.add("the interval should contain the share measured on the data; the share is the mean of "
                          "(rewards > threshold)")
            elif hi - lo < 0.8 * (t_hi - t_lo):
                hints.add("too narrow: a 95% interval cuts 2.5% of the bootstrap shares at each end")
            elif hi - lo > 1.25 * (t_hi - t_lo):
                hints.add("too wide: a 95% interval cuts 2.5% of the bootstrap shares at each end; each sample "
                          "has as many draws as there are states")
            else:
                hints.add("close, but not within Monte-Carlo error of a percentile bootstrap: percentiles 2.5 and "
                          "97.5 of the shares of the bootstrap samples")
    except _Raised as e:
        return not_yet(str(e))
    if hints:
        return not_yet("; ".join(sorted(hints)))
    return correct(f"within Monte-Carlo error on {len(cases)} data sets")


def check_welch_ci(fn, a=None, b=None) -> bool:
    """Notebook 05, exercise B: fn(a, b) = (diff, low, high), the mean of a - b and its 95%
    Welch interval for two independent samples (per-seed values of two policies)."""
    from scipy import stats
    from .plots import difference_ci
    rng = np.random.default_rng(6)
    cases = [(rng.normal(0.1, 0.02, 3), rng.normal(0.12, 0.03, 3)), (rng.normal(5, 1, 5), rng.normal(4, 3, 8))]
    if a is not None:
        cases.insert(0, (np.asarray(a, float), np.asarray(b, float)))
    hints = []
    try:
        for x, y in cases:
            out = _call(fn, x.copy(), y.copy())
            try:
                d, lo, hi = (float(v) for v in out)
            except (TypeError, ValueError):
                return not_yet("return three numbers, (difference, low, high)")
            t_d, t_lo, t_hi = difference_ci(x, y)
            if all(math.isclose(u, v, rel_tol=1e-6, abs_tol=1e-9) for u, v in ((d, t_d), (lo, t_lo), (hi, t_hi))):
                continue
            if not math.isclose(d, t_d, rel_tol=1e-6, abs_tol=1e-9):
                hints.append("the difference is mean(a) - mean(b)")
                break
            half, t_half = (hi - lo) / 2, (t_hi - t_lo) / 2
            se = math.sqrt(x.var(ddof=1) / len(x) + y.var(ddof=1) / len(y))
            se0 = math.sqrt(x.var() / len(x) + y.var() / len(y))
            if math.isclose(half, 1.959964 * se, rel_tol=1e-3):
                hints.append("with a handful of seeds the normal 1.96 is far too small: use Student's t with "
                             "Welch's degrees of freedom")
            elif math.isclose(half, stats.t.ppf(0.975, len(x) + len(y) - 2) * se, rel_tol=1e-4):
                hints.append("Welch's degrees of freedom come from the two variances, not n_a + n_b - 2")
            elif math.isclose(half / se0, t_half / se, rel_tol=1e-4):
                hints.append("use the sample variance, ddof=1")
            else:
                hints.append("half-width = t_{0.975, dof} · sqrt(var_a/n_a + var_b/n_b), with Welch's dof")
            break
    except _Raised as e:
        return not_yet(str(e))
    if hints:
        return not_yet(hints[0])
    return correct(f"equal to Welch's interval on {len(cases)} pairs of samples")


# =============================================================== notebook 06
def check_lstm_branch_params(fn) -> bool:
    """Notebook 06, exercise A: fn(d, H=64, N=8) = trainable parameters of the LSTM history
    branch nn.LSTM(d, H) + Linear(H, N)."""
    r = _branch_param_round(fn, "lstm", "H")
    if isinstance(r, bool):
        return r
    cases, got, ok, head = r
    near = lambda f: all(g == f(d, H, N) for g, (d, H, N, _) in zip(got, cases))     # noqa: E731
    if ok[0]:
        hint = "right on Hopper but not at every size: write it in d, H and N"
    elif near(lambda d, H, N: 4 * H * (d + H) + 4 * H + H * N + N):
        hint = "torch's nn.LSTM keeps two bias vectors per layer (one with the input weights, one with the hidden)"
    elif near(lambda d, H, N: 4 * H * (d + H) + 8 * H) or near(lambda d, H, N: 4 * H * (d + H) + 4 * H):
        hint = "the Linear(H, N) after the LSTM has parameters too"
    elif near(lambda d, H, N: H * (d + H) + 2 * H + H * N + N):
        hint = "an LSTM has four gates (input, forget, cell, output), each with its own weights and biases"
    else:
        hint = "list them: for n, p in LSTMHistory(11, Config()).named_parameters(): print(n, tuple(p.shape))"
    return not_yet(f"{head}; {hint}")


# log pi(a~|s) of a batch of four, for two cases; the target entropy is -|A| = -3 on Hopper.
ENTROPY_CASES = {"case 1": ((0.9,), (2.4,), (1.1,), (1.6,)), "case 2": ((3.1,), (5.0,), (4.4,), (4.3,))}


def check_entropy_direction(answer) -> bool:
    """Notebook 06, exercise B: {"case 1": "up"/"down", "case 2": ...}: the direction of
    alpha_ent after one step of SAC's entropy-coefficient loss on each case of ENTROPY_CASES."""
    import torch
    from .model_io import make_agent
    truth = {}
    for name, rows in ENTROPY_CASES.items():
        agent = make_agent("Hopper-v4", "sac", hidden_dim=32, device="cpu")   # alpha_ent = 1, target -|A|
        before = agent.entropy_coef.item()
        agent.entropy_opt.zero_grad(set_to_none=True)
        agent.entropy_loss(torch.tensor(rows)).backward()
        agent.entropy_opt.step()
        truth[name] = "up" if agent.entropy_coef.item() > before else "down"
    if unanswered(answer):
        return not_yet(NOT_ANSWERED)
    if not isinstance(answer, dict) or set(answer) != set(truth):
        return not_yet('the answer should be a dict {"case 1": "up" or "down", "case 2": "up" or "down"}')
    given = {k: str(v).strip().lower() for k, v in answer.items()}
    if any(v not in ("up", "down") for v in given.values()):
        return not_yet('answer each case with "up" or "down"; the loss is sac.SACAgent.entropy_loss, and a '
                       "gradient step moves log alpha_ent against its gradient")
    right = sum(given[k] == truth[k] for k in truth)
    if right == len(truth):
        return correct("both cases")
    naive = {k: "up" if np.mean(v) > 0 else "down" for k, v in ENTROPY_CASES.items()}
    if given == naive:
        hint = "compare the entropy -mean(log pi) with the target entropy -|A|, not with 0"
    elif right == 0:
        hint = ("the loss is -mean(log alpha_ent * (log pi + target)); what is its gradient in log alpha_ent, "
                "and which way does a descent step go?")
    else:
        hint = "for each case compute mean(log pi) + target entropy; its sign decides"
    return not_yet(f"{right} of {len(truth)} right; {hint}")


# =============================================================== notebook 07
TASK_VALUE_FIELDS = ("encoder_lr", "target_policy_noise", "noise_clip")


def check_task_values(answer: dict, env_id: str = "dm_control/quadruped-run-v0") -> bool:
    """Notebook 07, exercise 1: {preset: {field: value}} for the fields of TASK_VALUE_FIELDS, as
    each preset trains on env_id (its preset values with the env's overrides, config.make_config)."""
    from .config import make_config
    if unanswered(answer) or (isinstance(answer, dict) and all(unanswered(v) for v in answer.values())):
        return not_yet(NOT_ANSWERED)
    if not isinstance(answer, dict) or not all(isinstance(v, dict) for v in answer.values()):
        return not_yet("the answer should be a dict {preset: {field: value, ...}, ...}")
    wrong, missing = [], []
    for preset, values in answer.items():
        cfg = make_config(preset, env_id=env_id)
        for name in TASK_VALUE_FIELDS:
            v = values.get(name, ...)
            if unanswered(v):
                missing.append(f"{preset}.{name}")
                continue
            try:
                ok = math.isclose(float(v), float(getattr(cfg, name)), rel_tol=1e-9)
            except (TypeError, ValueError):
                ok = False
            if not ok:
                wrong.append(f"{preset}.{name}")
    if missing:
        return not_yet(f"still to fill in: {', '.join(missing)}")
    if wrong:
        return not_yet(f"not the value the preset trains with: {', '.join(wrong)}; the H.2 values go to the HA3C "
                       "family only (config.FAMILY, config.ENV_OVERRIDES); the others keep their preset's values")
    return correct(f"{len(answer)} presets")


def check_running_hours(fn) -> bool:
    """Notebook 07, exercise 2: fn(t_update, t_act, t_eval, t_env, start_steps, eval_freq,
    eval_episodes, T) -> hours of 1M steps, compared with running_time.hours on made-up parts."""
    from .running_time import hours
    cases = [(0.02, 0.001, 0.0005, 0.0004, 25_000, 5_000, 10, 1000),
             (0.005, 0.002, 0.001, 0.003, 10_000, 10_000, 5, 500),
             (0.1, 0.0, 0.0, 0.0, 500_000, 1_000_000, 1, 1000)]          # updates alone, after a long warm-up
    try:
        got = [float(_call(fn, *c)) for c in cases]
    except _Raised as e:
        return not_yet(str(e))
    except (TypeError, ValueError):
        return not_yet("the function should return a number of hours")
    truth = [hours(*c) for c in cases]
    if all(math.isclose(g, t, rel_tol=1e-6) for g, t in zip(got, truth)):
        return correct("all three made-up cases")
    if math.isclose(got[0], truth[0] * 3600, rel_tol=1e-6):
        return not_yet("the parts are in seconds; the answer is in hours")
    if not math.isclose(got[2], truth[2], rel_tol=1e-6):
        return not_yet("with free acting and env steps, the hours are the updates alone: one per step after start_steps")
    return not_yet("count the evaluation steps: an evaluation at step 0 and every eval_freq steps, each of "
                   "eval_episodes episodes of T steps, each step an env step plus a deterministic action")


def check_stacked_linear(fn) -> bool:
    """Notebook 07, exercise 3: fn(x (S, B, i), weight (S, o, i), bias (S, o)) -> (S, B, o), seed s
    computing F.linear(x[s], weight[s], bias[s]); compared with that loop."""
    import torch
    import torch.nn.functional as F
    g = torch.Generator().manual_seed(7)
    S, B, i, o = 3, 5, 4, 2
    x, w, b = torch.randn(S, B, i, generator=g), torch.randn(S, o, i, generator=g), torch.randn(S, o, generator=g)
    truth = torch.stack([F.linear(x[s], w[s], b[s]) for s in range(S)])
    try:
        got = _call(fn, x, w, b)
        no_bias = _call(fn, x, w, torch.zeros_like(b))
    except _Raised as e:
        return not_yet(str(e) + " (each seed: x[s] @ weight[s].T + bias[s]; torch.baddbmm or torch.einsum do all at once)")
    if not isinstance(got, torch.Tensor) or tuple(got.shape) != (S, B, o):
        shape = tuple(got.shape) if isinstance(got, torch.Tensor) else type(got).__name__
        return not_yet(f"the output should have shape (S, B, out) = {(S, B, o)}, got {shape}")
    if torch.allclose(got, truth, atol=1e-5):
        return correct("each seed's layer, all seeds in one call")
    if torch.allclose(no_bias, truth - b[:, None, :], atol=1e-5):
        return not_yet("the weights are right; add each seed's bias, bias[s], to its rows")
    if torch.allclose(got[1:], torch.stack([F.linear(x[s], w[0], b[0]) for s in range(1, S)]), atol=1e-5):
        return not_yet("seed s must use its own weight[s] and bias[s], not seed 0's")
    return not_yet("seed s's output is x[s] @ weight[s].T + bias[s]: transpose each seed's weight (out, in) to (in, out)")


# Every checker, by notebook: the tests run each notebook's solutions through these.
CHECKERS = {
    "00": (check_config_diff, check_history_branch_params),
    "01": (check_b_returns, check_decimals_for_order),
    "02": (check_window_rule, check_newton_weights),
    "03": (check_conv_shape, check_encoder_params),
    "04": (check_lap_priority, check_lap_huber),
    "05": (check_bootstrap_ci, check_welch_ci),
    "06": (check_lstm_branch_params, check_entropy_direction),
    "07": (check_task_values, check_running_hours, check_stacked_linear),
}
