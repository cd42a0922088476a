"""Exact network outputs for prefixes of trajectories, batched: what training and evaluation call.

"The output for prefix n" is the network applied to the first n samples alone.
How each architecture gets it without running every prefix from scratch:

* **One pass** (LSTM with causal or no preprocessing; transformer with causal
  preprocessing and causal attention): nothing a later sample does changes an
  earlier output, so one pass over the whole trajectory gives step n-1 = prefix n.
* **LSTM, centred preprocessing (the paper's)**: features at positions
  ``<= n - 1 - lookahead`` do not depend on samples after n-1, so one pass gives
  the LSTM state after them, shared by every longer prefix.  Per prefix only the
  last ``min(n, lookahead)`` features are recomputed from a window of the prefix,
  and the LSTM runs those steps from the shared state.
* **Transformer with full attention, and P&F**: every row attends to every other
  row of its prefix, so each prefix is encoded on its own (batched, with a key
  mask over right padding).  Centred preprocessing is computed per prefix length.

``tests/test_intent.py`` checks each against running the prefix on its own.
"""

from __future__ import annotations

from collections import defaultdict

import torch

from hrc_viz.intent.models import LSTMNet, PFNet, TransformerNet, sequence_context


def pad(seqs: list[torch.Tensor]) -> tuple[torch.Tensor, torch.Tensor]:
    """Right-pad ``(T_i, C)`` tensors with their last row; return ``(B, T, C)`` and lengths."""
    lengths = torch.tensor([len(s) for s in seqs], device=seqs[0].device)
    T = int(lengths.max())
    out = torch.stack(
        [torch.cat([s, s[-1:].expand(T - len(s), -1)]) if len(s) < T else s for s in seqs]
    )
    return out, lengths


def prefix_logits(
    model: torch.nn.Module, xs: list[torch.Tensor], pairs: list[tuple[int, int]]
) -> torch.Tensor:
    """Logits ``(P, m)`` for prefix ``n`` of trajectory ``xs[b]`` for each ``(b, n)`` in ``pairs``."""
    if isinstance(model, LSTMNet):
        return _lstm(model, xs, pairs)
    if isinstance(model, (TransformerNet, PFNet)):
        return _transformer(model, xs, pairs)
    raise TypeError(f"no prefix computation for {type(model).__name__}")


def _lstm(model: LSTMNet, xs: list[torch.Tensor], pairs: list[tuple[int, int]]) -> torch.Tensor:
    x, _ = pad(xs)
    features = model.front(x)  # (B, T, 256); exact for positions that see no padding
    look = model.cfg.lookahead
    if look == 0:
        logits = model.output(model.lstm(features)[0], features, x, *sequence_context(x))
        return torch.stack([logits[b, n - 1] for b, n in pairs])

    # Shared LSTM states after each position, stepping one sample at a time.
    needed = sorted({n - look for _, n in pairs if n > look})
    states: dict[int, tuple[torch.Tensor, torch.Tensor]] = {}
    if needed:
        state = None
        for t in range(needed[-1]):
            _, state = model.lstm(features[:, t : t + 1], state)
            if t + 1 in needed:
                states[t + 1] = state  # after positions 0..t

    context = 2 * look + 2  # inputs before the recomputed positions that their features depend on
    groups: dict[int, list[int]] = defaultdict(list)
    for i, (_, n) in enumerate(pairs):
        groups[min(n, context)].append(i)
    out: list[torch.Tensor | None] = [None] * len(pairs)
    for width, members in groups.items():
        windows = torch.stack([xs[pairs[i][0]][pairs[i][1] - width : pairs[i][1]] for i in members])
        recompute = min(width, look)
        feats = model.front(windows)[:, -recompute:]  # (G, r, 256)
        if pairs[members[0]][1] > look:
            h = torch.cat(
                [states[pairs[i][1] - look][0][:, pairs[i][0] : pairs[i][0] + 1] for i in members],
                dim=1,
            )
            c = torch.cat(
                [states[pairs[i][1] - look][1][:, pairs[i][0] : pairs[i][0] + 1] for i in members],
                dim=1,
            )
            y, _ = model.lstm(feats, (h, c))
        else:
            y, _ = model.lstm(feats)
        first = torch.stack([xs[pairs[i][0]][0] for i in members])  # the reach's first row
        index = torch.tensor([pairs[i][1] - 1 for i in members], device=first.device)
        logits = model.output(y[:, -1], feats[:, -1], windows[:, -1], first, index)
        for j, i in enumerate(members):
            out[i] = logits[j]
    return torch.stack(out)


def _transformer(
    model: TransformerNet | PFNet, xs: list[torch.Tensor], pairs: list[tuple[int, int]]
) -> torch.Tensor:
    prefixes = [xs[b][:n] for b, n in pairs]
    if isinstance(model, PFNet) or model.cfg.lookahead == 0:
        # Per-sample or causal front end: padding after a prefix changes none of its features.
        x, lengths = pad(prefixes)
        return model(x, lengths)
    # Centred preprocessing depends on where the prefix ends: compute it per prefix length.
    groups: dict[int, list[int]] = defaultdict(list)
    for i, p in enumerate(prefixes):
        groups[len(p)].append(i)
    feats: list[torch.Tensor | None] = [None] * len(prefixes)
    for members in groups.values():
        f = model.front(torch.stack([prefixes[i] for i in members]))
        for j, i in enumerate(members):
            feats[i] = f[j]
    h, lengths = pad(feats)
    return model.classify(h, lengths)
