"""Analysis on top of the plant and controllers: the paper reproduction, metrics, figures."""
