"""delta_node_common.throttle: a suppressed throttled log line through rclpy and through
ThrottledLogger (the nodes' 1 kHz callbacks use the latter; docs/performance.md)."""
import pathlib
import sys

sys.path.insert(0, str(pathlib.Path(__file__).parent))
from _timing import median_seconds  # noqa: E402


def run():
    import rclpy
    from delta_node_common.throttle import ThrottledLogger
    context = rclpy.Context()
    rclpy.init(context=context)
    try:
        node = rclpy.create_node('delta_bench_logging', context=context)
        logger = node.get_logger()
        logger.warn('bench: printed once', throttle_duration_sec=3600.0)
        say = ThrottledLogger(logger)
        say.warn('bench', 'bench: printed once', every_s=3600.0)
        # the same call site each time: rclpy suppresses all but the first, after locating the caller
        rclpy_cost = median_seconds(lambda: logger.warn('bench: printed once', throttle_duration_sec=3600.0),
                                    repeat=5, number=200)
        ours = median_seconds(lambda: say.warn('bench', 'bench: printed once', every_s=3600.0), repeat=5,
                              number=20000)
        node.destroy_node()
    finally:
        rclpy.shutdown(context=context)
    return [dict(name='suppressed throttled warning, rclpy', value=rclpy_cost * 1e6, unit='us',
                 target='(what a node paid per call before)', ok=None),
            dict(name='suppressed throttled warning, ThrottledLogger', value=ours * 1e6, unit='us',
                 target=f'{rclpy_cost / ours:.0f}x cheaper', ok=None)]
