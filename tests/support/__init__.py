"""What the tests, the benchmark and ``assets/build_game.py`` build their inputs with; not part of the library."""
