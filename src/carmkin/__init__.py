"""carmkin: reproducible learning of C-arm + operating-table kinematics."""

__version__ = "0.1.0"
