"""Command-line entry points (the composition root); nothing in drawbot imports them."""
