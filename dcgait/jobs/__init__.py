"""The Hydra jobs behind ``dcgait <job>`` (:mod:`dcgait.cli`), one module each, configured
from ``dcgait/conf``. Nothing in the package imports a job."""
