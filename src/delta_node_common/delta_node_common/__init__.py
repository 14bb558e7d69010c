"""What every node of the stack shares: its ``main()`` (:mod:`.main`), the spin loop
(:mod:`.fast_spin`), the topics' QoS (:mod:`.qos`), the middleware profile
(:mod:`.middleware`) and the start-up error hook (:mod:`.startup`).

Importing the package installs the start-up hook, so a node whose install is
incomplete says in one line what is missing.
"""
from .startup import install_hook as _install_hook

_install_hook()
