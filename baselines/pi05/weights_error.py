"""pi0.5's weights error, in its own module: both checkpoint readers (`weights`, `openpi_weights`) raise it."""


class WeightsError(ValueError):
    """A checkpoint does not fit the model; the message lists the first offending keys."""
