"""Co-simulation master for the bicycle and rider FMUs, on fmpy's FMU2Slave."""

__all__: list[str] = []
