"""The one error type every loader raises for bad input."""


class ConfigError(ValueError):
    """Bad user input: a config, motor file, drag table, wind file or flag.

    The message is one line that names the file, the table and key (or the line), the value
    found and what was expected, e.g.
    ``configs/x.toml: [launch] `rail_length_m` must be positive, got -1.0``.
    The CLI prints it and exits with code 2.
    """
