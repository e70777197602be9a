"""``python -m rotorjax ...`` is the ``rotorjax`` command."""

from rotorjax.cli import app

if __name__ == "__main__":
    app(prog_name="rotorjax")
