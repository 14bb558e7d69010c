#!/usr/bin/env python3
"""Does this ROS 2 installation support SROS2 (DDS security)? Prints what rcl/Fast DDS answer.

Creates a throw-away keystore layout (placeholder files: enough to get past rcl's checks to
the middleware) and starts one node with ROS_SECURITY_ENABLE=true. With the PyPI wheels the
middleware refuses: Fast DDS was built without its security plugins (see docs/network.md).
"""
import os
import pathlib
import subprocess
import sys
import tempfile

PROBE = '''
import rclpy
try:
    rclpy.init()
    rclpy.create_node("delta_security_probe")
    print("RESULT: secure node created (security available)")
except Exception as exc:
    print("RESULT: refused:", str(exc).splitlines()[0])
'''


def main() -> int:
    with tempfile.TemporaryDirectory() as tmp:
        enclave = pathlib.Path(tmp) / 'enclaves' / 'delta'
        enclave.mkdir(parents=True)
        for name in ('identity_ca.cert.pem', 'cert.pem', 'key.pem', 'permissions_ca.cert.pem',
                     'governance.p7s', 'permissions.p7s'):
            (enclave / name).write_text('placeholder\n')
        env = dict(os.environ, ROS_SECURITY_ENABLE='true', ROS_SECURITY_STRATEGY='Enforce',
                   ROS_SECURITY_KEYSTORE=tmp, ROS_SECURITY_ENCLAVE_OVERRIDE='/delta',
                   ROS_AUTOMATIC_DISCOVERY_RANGE='LOCALHOST')
        res = subprocess.run([sys.executable, '-c', PROBE], env=env, capture_output=True, text=True, timeout=60)
    lines = [l for l in (res.stdout + res.stderr).splitlines() if 'RESULT' in l or 'Fast DDS' in l or 'compile' in l]
    print('\n'.join(lines))
    return 0


if __name__ == '__main__':
    sys.exit(main())
