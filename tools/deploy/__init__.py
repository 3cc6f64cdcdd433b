"""rc-deploy: deployments of several hosts -- supervised start (``up``), the network's state
(``status``), stop (``down``), the secure profile's credentials (``certs``); and rc-launch (``launch``), its
``up FILE --console``."""
