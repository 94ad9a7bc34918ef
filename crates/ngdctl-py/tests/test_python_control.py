"""python-control's own discrete-time dlqr and dare tests, with ngdctl's functions swapped in.

Copied from python-control 0.10.2 (https://python-control.org), whose license is:

    Copyright (c) 2009-2016 by California Institute of Technology
    Copyright (c) 2016-2024 by python-control developers
    All rights reserved.

    Redistribution and use in source and binary forms, with or without modification, are
    permitted provided that the following conditions are met:
    1. Redistributions of source code must retain the above copyright notice, this list of
       conditions and the following disclaimer.
    2. Redistributions in binary form must reproduce the above copyright notice, this list of
       conditions and the following disclaimer in the documentation and/or other materials
       provided with the distribution.
    3. Neither the name of the California Institute of Technology nor the names of its
       contributors may be used to endorse or promote products derived from this software
       without specific prior written permission.

    THIS SOFTWARE IS PROVIDED BY THE COPYRIGHT HOLDERS AND CONTRIBUTORS "AS IS" AND ANY EXPRESS
    OR IMPLIED WARRANTIES, INCLUDING, BUT NOT LIMITED TO, THE IMPLIED WARRANTIES OF
    MERCHANTABILITY AND FITNESS FOR A PARTICULAR PURPOSE ARE DISCLAIMED. IN NO EVENT SHALL
    CALTECH OR THE CONTRIBUTORS BE LIABLE FOR ANY DIRECT, INDIRECT, INCIDENTAL, SPECIAL,
    EXEMPLARY, OR CONSEQUENTIAL DAMAGES (INCLUDING, BUT NOT LIMITED TO, PROCUREMENT OF
    SUBSTITUTE GOODS OR SERVICES; LOSS OF USE, DATA, OR PROFITS; OR BUSINESS INTERRUPTION)
    HOWEVER CAUSED AND ON ANY THEORY OF LIABILITY, WHETHER IN CONTRACT, STRICT LIABILITY, OR
    TORT (INCLUDING NEGLIGENCE OR OTHERWISE) ARISING IN ANY WAY OUT OF THE USE OF THIS
    SOFTWARE, EVEN IF ADVISED OF THE POSSIBILITY OF SUCH DAMAGE.

From control/tests/mateqn_test.py (author Bjorn Olofsson): test_dare, test_dare_compare,
test_dare_g, test_dare_g2 and the dare half of test_raise. From control/tests/statefbk_test.py
(RMM): check_DLQR, test_DLQR_3args, test_DLQR_4args, test_lqr_badmethod, test_lqr_call_format,
test_dare and the dlqr half of test_lqr_discrete, for dlqr. Tolerances are unchanged. What is
changed, each a deliberate difference listed in the README's "From Python" section:

* python-control's exception classes are ngdctl's: ControlDimension -> ngdctl.DimensionError
  (a ValueError), ControlArgument -> ngdctl.ArgumentError (a TypeError); ngdctl does not
  import python-control, so its classes cannot derive from python-control's.
* message patterns that name python-control's own wording ("dsys must be discrete") match
  ngdctl's ("must be a discrete-time state-space system"); the others match unchanged.
* method=: ngdctl's methods (None, "doubling", "plain", "newton", "pencil") in place of
  'slycot' and 'scipy', which are unknown methods in ngdctl (test_lqr_slycot_not_installed,
  which expects control's ControlSlycot for 'slycot', does not apply).
* stabilizing=False (python-control: slycot only) is an ArgumentError: ngdctl returns only
  the stabilizing solution.

Not copied: test_lqr_errors and test_lqr_integral_discrete (integral_action=, not yet in
ngdctl), testDLQR_warning (an xfail in python-control itself), the continuous-time lqr/care
tests, and stochsys_test.py's dlqe tests (ngdctl has no estimator yet).
"""

import numpy as np
from numpy import array
from numpy.testing import assert_array_almost_equal, assert_array_less
import pytest
from scipy.linalg import eigvals, solve

import control as ct
from control import rss, ss, tf

import ngdctl
from ngdctl import dare, dlqr

ControlDimension = ngdctl.DimensionError
ControlArgument = ngdctl.ArgumentError


# ---------------------------------------------------------------- mateqn_test.py
class TestMatrixEquations:
    def test_dare(self):
        A = array([[-0.6, 0], [-0.1, -0.4]])
        Q = array([[2, 1], [1, 0]])
        B = array([[2, 1], [0, 1]])
        R = array([[1, 0], [0, 1]])

        X, L, G = dare(A, B, Q, R)
        Gref = solve(B.T @ X @ B + R, B.T @ X @ A)
        assert_array_almost_equal(Gref, G)
        assert_array_almost_equal(
            X, A.T @ X @ A - A.T @ X @ B @ Gref + Q)
        # check for stable closed loop
        lam = eigvals(A - B @ G)
        assert_array_less(abs(lam), 1.0)

        A = array([[1, 0], [-1, 1]])
        Q = array([[0, 1], [1, 1]])
        B = array([[1], [0]])
        R = 2

        X, L, G = dare(A, B, Q, R)
        AtXA = A.T @ X @ A
        AtXB = A.T @ X @ B
        BtXA = B.T @ X @ A
        BtXB = B.T @ X @ B
        assert_array_almost_equal(
            X, AtXA - AtXB @ solve(BtXB + R, BtXA) + Q)
        assert_array_almost_equal(BtXA / (BtXB + R), G)
        # check for stable closed loop
        lam = eigvals(A - B @ G)
        assert_array_less(abs(lam), 1.0)

    def test_dare_compare(self):
        A = np.array([[-0.6, 0], [-0.1, -0.4]])
        Q = np.array([[2, 1], [1, 0]])
        B = np.array([[2, 1], [0, 1]])
        R = np.array([[1, 0], [0, 1]])
        S = np.zeros((A.shape[0], B.shape[1]))
        E = np.eye(A.shape[0])

        # python-control compares method='scipy' with 'slycot'; here the standard call with
        # the generalized one at S = 0, E = I.
        X_std, L_std, G_std = dare(A, B, Q, R)
        X_gen, L_gen, G_gen = dare(A, B, Q, R, S, E)
        np.testing.assert_almost_equal(X_std, X_gen)
        np.testing.assert_almost_equal(L_std, L_gen)
        np.testing.assert_almost_equal(G_std, G_gen)

    def test_dare_g(self):
        A = array([[-0.6, 0], [-0.1, -0.4]])
        Q = array([[2, 1], [1, 3]])
        B = array([[1, 5], [2, 4]])
        R = array([[1, 0], [0, 1]])
        S = array([[1, 0], [2, 0]])
        E = array([[2, 1], [1, 2]])

        X, L, G = dare(A, B, Q, R, S, E)
        Gref = solve(B.T @ X @ B + R, B.T @ X @ A + S.T)
        assert_array_almost_equal(Gref, G)
        assert_array_almost_equal(
            E.T @ X @ E,
            A.T @ X @ A - (A.T @ X @ B + S) @ Gref + Q)
        # check for stable closed loop
        lam = eigvals(A - B @ G, E)
        assert_array_less(abs(lam), 1.0)

    def test_dare_g2(self):
        A = array([[-0.6, 0], [-0.1, -0.4]])
        Q = array([[2, 1], [1, 3]])
        B = array([[1], [2]])
        R = 1
        S = array([[1], [2]])
        E = array([[2, 1], [1, 2]])

        X, L, G = dare(A, B, Q, R, S, E)
        AtXA = A.T @ X @ A
        AtXB = A.T @ X @ B
        BtXA = B.T @ X @ A
        BtXB = B.T @ X @ B
        EtXE = E.T @ X @ E
        assert_array_almost_equal(
            EtXE, AtXA - (AtXB + S) @ solve(BtXB + R, BtXA + S.T) + Q)
        assert_array_almost_equal((BtXA + S.T) / (BtXB + R), G)
        # check for stable closed loop
        lam = eigvals(A - B @ G, E)
        assert_array_less(abs(lam), 1.0)

    def test_raise(self):
        """ Test exception raise for invalid inputs (the dare half) """

        # correct shapes and forms
        A = array([[1, 0], [-1, -1]])
        Q = array([[2, 1], [1, 2]])

        # these fail
        Afq = array([[1, 0, 0], [-1, -1, 0]])
        Qfq = array([[2, 1, 0], [1, 2, 0]])
        Qfs = array([[2, 1], [-1, 2]])

        B = array([[1, 0], [0, 1]])
        Bf = array([[1, 0], [0, 1], [1, 1]])
        R = Q
        Rfs = Qfs
        Rfq = Qfq
        S = array([[0, 0], [0, 0]])
        Sf = array([[0, 0, 0], [0, 0, 0]])
        E = array([[2, 1], [1, 2]])
        Ef = array([[2, 1], [1, 2], [1, 2]])

        with pytest.raises(ControlArgument):
            dare(A, B, Q, Rfs)
        for cdare in [dare]:
            with pytest.raises(ControlDimension):
                cdare(Afq, B, Q, R, S, E)
            with pytest.raises(ControlDimension):
                cdare(A, B, Qfq, R, S, E)
            with pytest.raises(ControlDimension):
                cdare(A, Bf, Q, R, S, E)
            with pytest.raises(ControlDimension):
                cdare(A, B, Q, R, S, Ef)
            with pytest.raises(ControlDimension):
                cdare(A, B, Q, Rfq, S, E)
            with pytest.raises(ControlDimension):
                cdare(A, B, Q, R, Sf, E)
            with pytest.raises(ControlArgument):
                cdare(A, B, Qfs, R, S, E)
            with pytest.raises(ControlArgument):
                cdare(A, B, Q, Rfs, S, E)


# ---------------------------------------------------------------- statefbk_test.py
class TestStatefbk:
    def check_DLQR(self, K, S, poles, Q, R):
        S_expected = Q
        K_expected = 0
        poles_expected = -np.squeeze(np.asarray(K_expected))
        np.testing.assert_array_almost_equal(S, S_expected)
        np.testing.assert_array_almost_equal(K, K_expected)
        np.testing.assert_array_almost_equal(poles, poles_expected)

    @pytest.mark.parametrize("method", [None, "doubling", "plain", "newton", "pencil"])
    def test_DLQR_3args(self, method):
        dsys = ss(0., 1., 1., 0., .1)
        Q, R = (np.array([[X]]) for X in [10., 2.])
        K, S, poles = dlqr(dsys, Q, R, method=method)
        self.check_DLQR(K, S, poles, Q, R)

    def test_DLQR_4args(self):
        A, B, Q, R = (np.array([[X]]) for X in [0., 1., 10., 2.])
        K, S, poles = dlqr(A, B, Q, R)
        self.check_DLQR(K, S, poles, Q, R)

    @pytest.mark.parametrize("cdlqr", [dlqr])
    def test_lqr_badmethod(self, cdlqr):
        A, B, Q, R = 0, 1, 10, 2
        with pytest.raises(ControlArgument, match="Unknown method"):
            K, S, poles = cdlqr(A, B, Q, R, method='nosuchmethod')

    @pytest.mark.parametrize("cdlqr", [dlqr])
    def test_lqr_call_format(self, cdlqr):
        # Create a random state space system for testing
        sys = rss(2, 3, 2)
        sys.dt = None           # treat as either continuous or discrete time

        # Weighting matrices
        Q = np.eye(sys.nstates)
        R = np.eye(sys.ninputs)
        N = np.zeros((sys.nstates, sys.ninputs))

        # Standard calling format
        Kref, Sref, Eref = cdlqr(sys.A, sys.B, Q, R)

        # Call with system instead of matricees
        K, S, E = cdlqr(sys, Q, R)
        np.testing.assert_array_almost_equal(Kref, K)
        np.testing.assert_array_almost_equal(Sref, S)
        np.testing.assert_array_almost_equal(Eref, E)

        # Pass a cross-weighting matrix
        K, S, E = cdlqr(sys, Q, R, N)
        np.testing.assert_array_almost_equal(Kref, K)
        np.testing.assert_array_almost_equal(Sref, S)
        np.testing.assert_array_almost_equal(Eref, E)

        # Inconsistent system dimensions
        with pytest.raises(ControlDimension, match="Incompatible dimen"):
            K, S, E = cdlqr(sys.A, sys.C, Q, R)

        # Incorrect covariance matrix dimensions
        with pytest.raises(ControlDimension, match="Q must be a square"):
            K, S, E = cdlqr(sys.A, sys.B, sys.C, R, Q)

        # Too few input arguments
        with pytest.raises(ControlArgument, match="not enough input"):
            K, S, E = cdlqr(sys.A, sys.B)

        # First argument is the wrong type (use SISO for non-slycot tests)
        sys_tf = tf(rss(3, 1, 1))
        sys_tf.dt = None        # treat as either continuous or discrete time
        with pytest.raises(ControlArgument, match="LTI system must be"):
            K, S, E = cdlqr(sys_tf, Q, R)

    @pytest.mark.parametrize("stabilizing", [True, False])
    def test_dare(self, stabilizing):
        """Test stabilizing and anti-stabilizing feedback, discrete"""
        A = np.diag([0.5, 2])
        B = np.identity(2)
        Q = np.identity(2)
        R = np.identity(2)
        S = np.zeros((2, 2))
        E = np.identity(2)

        if not stabilizing:
            # python-control: slycot only; ngdctl: only the stabilizing solution.
            with pytest.raises(ControlArgument, match="stabilizing=False"):
                dare(A, B, Q, R, S, E, stabilizing=stabilizing)
            return
        X, L, G = dare(A, B, Q, R, S, E, stabilizing=stabilizing)
        sgn = {True: -1, False: 1}[stabilizing]
        assert np.all(sgn * (np.abs(L) - 1) > 0)

    def test_lqr_discrete(self):
        """The dlqr half: a discrete-time system works, a continuous-time one is refused"""
        csys = ct.rss(2, 1, 1)
        dsys = ct.drss(2, 1, 1)
        Q = np.eye(2)
        R = np.eye(1)

        # ngdctl against python-control on the same discrete-time system.
        K_ngd, S_ngd, E_ngd = dlqr(dsys, Q, R)
        K_dlqr, S_dlqr, E_dlqr = ct.dlqr(dsys, Q, R)
        np.testing.assert_almost_equal(K_ngd, K_dlqr)
        np.testing.assert_almost_equal(S_ngd, S_dlqr)
        np.testing.assert_almost_equal(np.sort_complex(E_ngd), np.sort_complex(E_dlqr))

        # Calling dlqr() with a continuous-time system should raise an error
        with pytest.raises(ControlArgument, match="must be a discrete-time state-space system"):
            K, S, E = dlqr(csys, Q, R)
