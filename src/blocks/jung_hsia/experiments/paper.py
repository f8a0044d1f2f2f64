"""What Jung & Hsia report: the numbers of Tables 1 and 2 and the settings behind them."""

T = 0.005  # s
# The reproduction's engine: its runs agree with the numpy engine to 1e-12 (CT, A, B; tests/codegen),
# and it makes the 16 runs and the η sweeps take seconds instead of minutes. Where no C compiler
# can be had it falls back to numpy with a one-line notice. Scheme C's seed and η diagnostics are
# chaotic, so they keep the numpy engine, which gives the same numbers on every machine.
ENGINE = "compiled"
CIRCLE_PERIOD = 4.0  # s
COMPOSITE_PERIOD = 16.0  # s

TABLE1 = {  # circle, second cycle
    "A": {"eta": 0.006, "alpha": 0.9, "Ep": 0.0124, "Ev": 0.5330, "Ec": 0.0011},
    "B": {"eta": 0.06, "alpha": 0.9, "Ep": 0.0034, "Ev": 0.4586, "Ec": 0.0002},
    "C": {"eta": 0.05, "alpha": 0.9, "Ep": 0.0177, "Ev": 3.0141, "Ec": 0.0020},
}
TABLE2 = {  # composite trajectory, second cycle; only E_p is printed
    "A": {"eta": 0.005, "alpha": 0.9, "Ep": 0.20940},
    "B": {"eta": 0.03, "alpha": 0.9, "Ep": 0.07511},
    "C": {"eta": 0.01, "alpha": 0.9, "Ep": 3.5344},
}


def second_period(period: float, sample_time: float = T) -> tuple[int, int]:
    """First and last sample index of the second period (inclusive), e.g. 800 … 1599 for the
    4 s circle at T = 5 ms; ``sample_time`` in s."""
    n = int(round(period / sample_time))
    return n, 2 * n - 1
