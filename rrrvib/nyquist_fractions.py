"""Fractions of the sample rate at which frequency ranges end, each named once.

A discrete-time response is periodic in ``fs`` and symmetric about ``fs / 2`` (Nyquist); the
ranges below stop short of it by the margin their use needs.
"""

#: top of the grid on which discrete loops are evaluated (just below Nyquist)
GRID_TOP = 0.4999
#: top of the band where the W_t bound is fitted for a prewarped Tustin weight (its warped
#: frequencies reach Nyquist only in the limit)
TUSTIN_BOUND_TOP = 0.4995
#: top of the figures' frequency axis and of the W_t bound of a continuous design
PLOT_TOP = 0.49
#: upper edge of band-limited random excitation (room for the noise filter's roll-off)
EXCITE_TOP = 0.45
