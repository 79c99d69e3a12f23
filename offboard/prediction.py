"""Delay compensation: an estimate made at a measurement's time, predicted to now.

A position sample measured at tau reaches the position loop at t > tau (a GPS is 0.05-0.3 s
late). The laws estimate the state at tau, where the measurement belongs, and predict it to
t with the accelerations applied over [tau, t]: what a delayed-fusion estimator does (PX4's
EKF2 fuses GPS at its delayed time horizon and predicts to now with the IMU). The applied
acceleration is kept as a piecewise-constant history: the position loop records the
acceleration it commands, and each attitude sample may replace it from its own time on with
the acceleration that the measured attitude and the commanded thrust give (the attitude loop
is not instant: the measured tilt is what the vehicle does). Over a link with latency a
command acts only when it arrives: it is recorded at that time, and attitude samples that
arrive meanwhile are inserted before it.

Over [t0, t1] with h = t1 - t0 and the acceleration a(t) of the history, a double
integrator goes

    v(t1) = v(t0) + A1(t1) - A1(t0)
    p(t1) = p(t0) + h v(t0) + A2(t1) - A2(t0) - h A1(t0)

with A1 = integral of a and A2 = integral of A1, both kept cumulative at each record, so a
prediction costs one search of the history and no loop over it. Values are per axis, floats
or arrays (N,) of a batch that shares one clock.
"""
from bisect import bisect_right

PRUNE_RECORDS = 512  # drop records that no query can reach once this many have piled up


class AccelerationHistory:
    """Piecewise-constant applied acceleration (ENU, m/s^2), from its record times on."""

    def __init__(self, t_s, acc):
        zero = 0.0 * acc[0]
        self.times = [t_s]
        self.acc = [tuple(acc)]
        self.a1 = [(zero, zero, zero)]
        self.a2 = [(zero, zero, zero)]
        self.first = 0  # the oldest record a query may still need

    def record(self, t_s, acc):
        """acc applies from t_s on, until the next record. A record at a recorded time
        replaces that one; one between records (an attitude sample older than a command
        still on its way over the link) is inserted there; one older than any query may
        still need is ignored."""
        times = self.times
        if t_s > times[-1]:  # appended (every command, and every attitude sample in one process)
            times.append(t_s)
            self.acc.append(tuple(acc))
            self.a1.append(None)
            self.a2.append(None)
            self._integrate(len(times) - 1)
            return
        if t_s == times[-1]:  # the last one replaced (an attitude sample at the command's time): no search
            self.acc[-1] = tuple(acc)
            return
        if t_s < times[self.first]:
            return
        k = bisect_right(times, t_s) - 1
        if times[k] != t_s:
            k += 1
            times.insert(k, t_s)
            self.acc.insert(k, tuple(acc))
            self.a1.insert(k, None)
            self.a2.insert(k, None)
        else:  # replaced: its own integrals end at its time, only those after it change
            self.acc[k] = tuple(acc)
            k += 1
        for j in range(max(k, 1), len(times)):  # the integrals from k on (a few pending records)
            self._integrate(j)

    def _integrate(self, j):
        """The cumulative integrals at record j from record j - 1's."""
        h = self.times[j] - self.times[j - 1]
        a, a1, a2 = self.acc[j - 1], self.a1[j - 1], self.a2[j - 1]
        half_h2 = 0.5 * h * h
        self.a1[j] = (a1[0] + h * a[0], a1[1] + h * a[1], a1[2] + h * a[2])
        self.a2[j] = (a2[0] + h * a1[0] + half_h2 * a[0], a2[1] + h * a1[1] + half_h2 * a[1],
                      a2[2] + h * a1[2] + half_h2 * a[2])

    def _integrals_at(self, t_s):
        """(k, A1, A2) at t_s: k the record whose segment holds t_s (before the first: the
        first), the integrals inside it."""
        times = self.times
        if t_s >= times[-1]:  # "now" lies past the last record: no search
            k = len(times) - 1
        else:
            k = bisect_right(times, t_s, self.first) - 1
            if k < self.first:
                k = self.first
        s = t_s - times[k]
        ax, ay, az = self.acc[k]
        v1x, v1y, v1z = self.a1[k]
        v2x, v2y, v2z = self.a2[k]
        half_s2 = 0.5 * s * s
        return k, (v1x + s * ax, v1y + s * ay, v1z + s * az), (
            v2x + s * v1x + half_s2 * ax, v2y + s * v1y + half_s2 * ay, v2z + s * v1z + half_s2 * az)

    def value_at(self, t_s):
        """The acceleration that applies at t_s (before the first record: the first's)."""
        return self.acc[self._integrals_at(t_s)[0]]

    def change(self, t0_s, t1_s):
        """(dp, dv, da) per axis over [t0, t1] of the history's change since t0, a(t) - a(t0):
        its double and single integrals and its value at t1. What a slowly measured signal
        (offboard.controllers' accelerometer disturbance) adds to a prediction that held it
        at its value of t0."""
        (a0, a1), span = self._span(t0_s, t1_s)
        return change_since(t1_s - t0_s, span, a0, a1)

    def increments(self, t0_s, t1_s):
        """(dv, dp) per axis over [t0, t1]: v(t1) = v(t0) + dv, p(t1) = p(t0) + h v(t0) + dp,
        for the history's acceleration alone. Queries move forward: records before t0 are
        released."""
        return self._span(t0_s, t1_s)[1]

    def _span(self, t0_s, t1_s):
        """((a(t0), a(t1)), increments(t0, t1)): each end looked up once; then records before
        t0 are released."""
        k0, a1_0, a2_0 = self._integrals_at(t0_s)
        k1, a1_1, a2_1 = self._integrals_at(t1_s)
        ends = self.acc[k0], self.acc[k1]  # read before the release may prune them
        self._release(k0)
        return ends, span_increments(t1_s - t0_s, a1_0, a2_0, a1_1, a2_1)

    def increments_on(self, t0_s, t1_s, t2_s):
        """increments(t0, t1) and increments(t1, t2), t1 looked up once (the position loop's
        two spans: the last measurement interval, and from the measurement to now)."""
        k0, a1_0, a2_0 = self._integrals_at(t0_s)
        _, a1_1, a2_1 = self._integrals_at(t1_s)
        _, a1_2, a2_2 = self._integrals_at(t2_s)
        self._release(k0)
        return (span_increments(t1_s - t0_s, a1_0, a2_0, a1_1, a2_1),
                span_increments(t2_s - t1_s, a1_1, a2_1, a1_2, a2_2))

    def _release(self, k0):
        """Queries move forward: records before k0 are no longer needed."""
        self.first = k0
        if k0 > PRUNE_RECORDS:
            for seq in (self.times, self.acc, self.a1, self.a2):
                del seq[:k0]
            self.first = 0


def span_increments(h, a1_0, a2_0, a1_1, a2_1):
    """(dv, dp) over a span of h from the integrals (A1, A2) at its ends. Pure (numba
    compiles it for offboard.compiled's history on arrays)."""
    return ((a1_1[0] - a1_0[0], a1_1[1] - a1_0[1], a1_1[2] - a1_0[2]),
            (a2_1[0] - a2_0[0] - h * a1_0[0], a2_1[1] - a2_0[1] - h * a1_0[1], a2_1[2] - a2_0[2] - h * a1_0[2]))


def change_since(h, increments, a0, a1):
    """AccelerationHistory.change from a span's increments (dv, dp) over h and the values a0,
    a1 at its ends: (dp, dv, da) of the change a(t) - a(t0)."""
    dv, dp = increments
    half_h2 = 0.5 * h * h
    return ((dp[0] - half_h2 * a0[0], dp[1] - half_h2 * a0[1], dp[2] - half_h2 * a0[2]),
            (dv[0] - h * a0[0], dv[1] - h * a0[1], dv[2] - h * a0[2]), (a1[0] - a0[0], a1[1] - a0[1], a1[2] - a0[2]))
