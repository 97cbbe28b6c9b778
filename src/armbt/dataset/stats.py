"""Feature statistics in LeRobot's ``meta/stats.json`` shape, per episode and over a dataset.

Per numeric feature (D values a frame): ``min``, ``max``, ``mean``, ``std`` (population), the
quantiles ``q01 q10 q50 q90 q99`` (each of shape (D,)) and ``count`` (frames, shape (1,)). Per camera:
the same per colour channel over sampled frames, scaled to 0..1, of shape (3, 1, 1) -- LeRobot's
convention, which samples about 100 frames of an episode (``sample_indices``) downsampled to about
150 px (``downsample``) rather than every pixel of every frame.

A dataset's statistics are the episodes' ones combined as LeRobot combines them: min of mins, max of
maxes, the count-weighted mean, the pooled variance ``sum n_i (var_i + (mean_i - mean)^2) / n`` and
count-weighted quantiles.
"""

from __future__ import annotations

import numpy as np

QUANTILES = (0.01, 0.10, 0.50, 0.90, 0.99)
QUANTILE_KEYS = tuple(f"q{int(q * 100):02d}" for q in QUANTILES)


def vector_stats(values: np.ndarray) -> dict[str, np.ndarray]:
    """Statistics of a (frames, D) array, per column."""
    a = np.asarray(values, dtype=np.float64)
    if a.ndim == 1:
        a = a[:, None]
    stats = {"min": a.min(axis=0), "max": a.max(axis=0), "mean": a.mean(axis=0), "std": a.std(axis=0)}
    for key, q in zip(QUANTILE_KEYS, np.quantile(a, QUANTILES, axis=0)):
        stats[key] = q
    stats["count"] = np.array([len(a)])
    return stats


def sample_indices(length: int) -> list[int]:
    """Which frames of an episode of ``length`` the image statistics look at (LeRobot's heuristic:
    ``length ** 0.75`` frames, at least 100 or all of them, at most 10 000, evenly spread)."""
    if length <= 0:
        return []
    n = max(min(100, length), min(int(length ** 0.75), 10_000))
    return np.round(np.linspace(0, length - 1, n)).astype(int).tolist()


def downsample(rgb: np.ndarray, target: int = 150, threshold: int = 300) -> np.ndarray:
    """Every k-th pixel so the longer side is about ``target`` (frames under ``threshold`` px as they are)."""
    h, w = rgb.shape[:2]
    if max(w, h) < threshold:
        return rgb
    k = int(w / target) if w > h else int(h / target)
    if h % k == 0 and w % k == 0:
        import cv2

        # the same pixels as rgb[::k, ::k] (nearest at a whole scale k takes pixel k * i), gathered into a
        # contiguous frame several times faster than numpy copies the strided view
        return cv2.resize(rgb, (w // k, h // k), interpolation=cv2.INTER_NEAREST)
    return rgb[::k, ::k]


def channel_histogram(image: np.ndarray) -> np.ndarray:
    """(3, 256) pixel counts per colour channel and level of an H x W x 3 uint8 frame (a grey H x W frame
    counts as the three equal channels it decodes to)."""
    import cv2

    image = np.ascontiguousarray(image)
    channels = [0] if image.ndim == 2 else range(image.shape[-1])
    counts = np.stack([cv2.calcHist([image], [c], None, [256], [0, 256]).ravel() for c in channels])
    counts = counts.astype(np.int64)  # (exact: float32 counts are whole numbers up to 2 ** 24 pixels)
    return np.repeat(counts, 3, axis=0) if image.ndim == 2 else counts


def image_stats(histograms: list[np.ndarray]) -> dict[str, np.ndarray]:
    """Per-channel statistics (shape (3, 1, 1), 0..1) of the sampled frames whose
    :func:`channel_histogram` s these are: the statistics :func:`vector_stats` gives for all their
    pixels (levels / 255) -- quantiles interpolated linearly between the order statistics as
    ``np.quantile`` does -- computed from the level counts instead of a sort of every pixel."""
    counts = np.sum(histograms, axis=0).astype(np.int64)  # (channels, 256)
    levels = np.arange(256) / 255.0
    n = counts.sum(axis=1)
    mean = counts @ levels / n
    var = counts @ levels**2 / n - mean**2
    present = counts > 0
    first = np.argmax(present, axis=1)
    last = 255 - np.argmax(present[:, ::-1], axis=1)
    stats = {"min": levels[first], "max": levels[last], "mean": mean, "std": np.sqrt(np.maximum(var, 0.0))}
    cumulative = np.cumsum(counts, axis=1)
    for key, q in zip(QUANTILE_KEYS, QUANTILES):
        values = []
        for c in range(len(counts)):
            h = (n[c] - 1) * q
            below = int(np.floor(h))
            lo = np.searchsorted(cumulative[c], below, side="right")  # the level of sorted pixel `below`
            hi = np.searchsorted(cumulative[c], min(below + 1, n[c] - 1), side="right")
            values.append(levels[lo] + (h - below) * (levels[hi] - levels[lo]))
        stats[key] = np.array(values)
    out = {key: value.reshape(-1, 1, 1) for key, value in stats.items()}
    out["count"] = np.array([len(histograms)])
    return out


def aggregate(per_episode: list[dict[str, dict[str, np.ndarray]]]) -> dict[str, dict[str, np.ndarray]]:
    """One set of statistics from several episodes' ones (see the module text)."""
    keys = sorted({key for stats in per_episode for key in stats})
    out = {}
    for key in keys:
        items = [stats[key] for stats in per_episode if key in stats]
        counts = np.array([float(s["count"][0]) for s in items])
        shape = (-1,) + (1,) * np.ndim(items[0]["mean"])
        w = counts.reshape(shape)
        total = counts.sum()
        means = np.stack([s["mean"] for s in items])
        mean = (means * w).sum(axis=0) / total
        var = ((np.stack([s["std"] for s in items]) ** 2 + (means - mean) ** 2) * w).sum(axis=0) / total
        merged = {"min": np.min(np.stack([s["min"] for s in items]), axis=0),
                  "max": np.max(np.stack([s["max"] for s in items]), axis=0),
                  "mean": mean, "std": np.sqrt(var)}
        for q in QUANTILE_KEYS:
            merged[q] = (np.stack([s[q] for s in items]) * w).sum(axis=0) / total
        merged["count"] = np.array([int(total)])
        out[key] = merged
    return out


def to_json(stats: dict[str, dict[str, np.ndarray]]) -> dict:
    """Nested lists (what ``meta/stats.json`` holds)."""
    return {key: {name: np.asarray(value).tolist() for name, value in feature.items()}
            for key, feature in stats.items()}


def from_json(data: dict) -> dict[str, dict[str, np.ndarray]]:
    return {key: {name: np.asarray(value) for name, value in feature.items()} for key, feature in data.items()}
