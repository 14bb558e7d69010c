"""Timing helpers shared by the benchmarks."""
import statistics
import time


def median_seconds(fn, repeat=7, number=None, min_time=0.2):
    """Median wall time of one call of fn(), over ``repeat`` batches of ``number`` calls."""
    if number is None:
        number, t0 = 1, time.perf_counter()
        fn()
        once = max(time.perf_counter() - t0, 1e-7)
        number = max(1, int(min_time / once / repeat))
    samples = []
    for _ in range(repeat):
        t0 = time.perf_counter()
        for _ in range(number):
            fn()
        samples.append((time.perf_counter() - t0) / number)
    return statistics.median(samples)
