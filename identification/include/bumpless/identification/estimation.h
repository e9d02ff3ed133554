// Parameter estimation from a recorded run: equation-error method (mechanics) and full-model
// multiple shooting. Options -> Estimate... -> IdentificationResult.
//
// DESIGN.md sections 1 and 7. Parameters are named by the keys of ForEachField (params.h):
// "M", "b", "k", "F_offset", "F_C", "F_S", "v_s", "V0", "beta", "ra", ...; every parameter not
// listed as free keeps its value from `initial` (gravity g along the axis is a bench setting).
//
// Equation-error method (EstimateMechanical). With position y, force F = S (p1 - p2) (or the
// logged F), v and a from the zero-phase Savitzky-Golay differentiator (differentiator.h), the
// same filter applied to F and y so that the linear equation stays consistent, the momentum
// equation of plant.h (M a = S dP - L(y, v)) gives per sample
//
//   e_i(theta) = M a_i + L(y_i, v_i; theta) - F_i                                    [N]
//   L(y, v)    = M g + b v + k y + h(v) + F_offset,  h = Tustin/Stribeck friction
//
// Stage 1, linear least squares (Eigen, column-scaled QR) on the parameters that enter
// linearly: M, b, k, F_offset, F_C, with F_S tied to F_C (a fixed smooth sign tanh(v/v_t)) and
// v_s held. The regressors are obtained by evaluating LoadForce itself at unit parameter
// vectors, so no model formula is written twice. Stage 2, always run, Ceres on the full
// friction model (F_S, v_s may be free), one templated residual per sample on Jets through
// LoadForce/FrictionForce, starting at stage 1; its Jacobian gives the covariance. Note the
// filtered residuals are correlated over about one window, so the CIs of this method are
// optimistic by roughly sqrt(window / decorrelation length); they are indicative only.
//
// Instrumental variables (EquationErrorOptions::reference). On a closed-loop log the sensor
// noise is fed back: the controller's command at t_i answers the noise at t_i, so the true motion
// and force after t_i depend on it, and the zero-phase filter window around t_j (samples
// j - m ... j + m) mixes that noise with the motion it caused. The measured regressors
// x_j = (a_j, v_j, y_j, 1, ...) are then correlated with the equation error e_j (noise of the
// filtered second difference and of the filtered force), and least squares is biased
// (measured on data/logs/rig.csv: b +18 %, M +36 %, the truths outside their intervals). An
// instrument z_j correlated with x_j but not with any noise removes that: the reference
// position y_d of the program (independent of the noise: the program does not look at the
// sensors) through the same filter, z_j = the regressor columns at (y_d, v_d, a_d)_j. With J the
// weighted regressors (rows j, columns the free parameters), Z the instruments and the
// projection P = Z (Z^T Z)^-1 Z^T (column-scaled QR), the two-stage least-squares estimate is
//
//   theta = (J^T P J)^-1 J^T P (F - e0),   E[Z^T e] = 0  =>  theta consistent,
//
// (the model is linear in the free parameters: v_s fixed, F_S fixed or tied), and its covariance
// s^2 (Jh^T Jh)^-1, Jh = P J, s^2 = |e|^2 / (N - n) with e the structural residual
// F - e0 - J theta (not the projected one); the robust interval is the HAC sandwich of the
// scores Jh_j^T e_j over filter windows, as below. No nonlinear stage (least squares would undo
// the instrument). The price is precision where the reference carries little of a regressor's
// variance: on rig.csv b +1.0 %, k +0.03 % (141.4, 2500.8), but M 5.38 kg with a robust interval
// of about +-30 % (the slow moves of y_d hardly excite M; shooting resolves M to 0.2 % from the
// pressures). On a 1 kHz ZOH loop (the controller at the log rate) it needs zoh_force: with the
// sample kernel the instrument removes the noise bias but not the kernel's sampled-data bias,
// which is not noise (M 4.632 kg on 120 s of the rig's loop without noise, truth 5.9; the
// force-sampling check below finds it and withholds the interval); with zoh_force, over 10 noise
// seeds of that 120 s loop with the noise fed back, M 5.898 kg on average, spread 0.179 kg,
// mean robust standard error 0.271 kg (5.926 without noise, the bench's nominal ra in the
// rates; ClosedLoopTest.TheZohReferenceIVIsUnbiasedOverNoiseSeedsOfTheFedBackLoop). On rig.csv (8 s) both intervals hold the truth
// (5.38 [3.58, 7.19] and 6.65 [4.85, 8.46]): they are wide.
// The floor on rig.csv (tests/identification/cramer_rao_test.cc, the Cramer-Rao bound from the
// log's excitation and the sensor noise stated in data/logs/rig.toml: 1 um, 0.1 bar, so 17.8 N
// of white noise on each force sample): no equation-error estimator can promise M within 1 % on
// these 8 s. With the motion known exactly the standard deviation of M is at least 0.107 kg
// (1.82 %), with the motion as logged (the position samples as nuisances, errors in variables)
// 0.116 kg (1.96 %), a 95 % half-width of 3.8 %: the force noise, not the method. The bound goes
// as 1 / sqrt(T); a 95 % half-width of 1 % needs 118 s of the same program (15 repetitions: M
// 5.896 kg +- 0.91 % there with the motion known, closed_loop_test). Shooting's 0.23 % on the
// same log (M, b, k, F_offset, ra free) comes from the hydraulic mode with beta known; with beta
// free its bound is 1.76 %, the same floor. This method's own intervals are far above the
// bound (reference IV with zoh_force on the 120 s loop: +-8.8 %): it differentiates the noisy
// position and its instrument is weak.
// From a log: its y_d column (Log::y_d, the command channel that rig controllers record and
// `bumpless simulate` writes), IdentifyOptions::reference_instrument, `identify --iv-reference`.
// Without a reference, instrument_lag = L > 0 takes the measured regressors L samples earlier
// as instruments, z_j = x_{j-L}: the noise in x_{j-L}, and the state it reflects (which the
// fed-back noise reaches only after it), is independent of the noise in e_j once L is beyond
// the filter windows (L >= 2 m + 3). Consistent, but weak where the motion decorrelates within
// L samples: on rig.csv, L = 60, M 5.65 kg with a robust interval [0.57, 10.7] kg, b 149.5, k
// 2474 (truths 5.9, 140, 2500 inside; `bumpless identify data/logs/rig.csv --method
// equation-error --iv-lag 60`). The instrument matrices are held whole (N x n each).
//
// Past-sample instruments (EquationErrorOptions::past_instruments = K; `identify --iv-past K`).
// Where the loss is, measured on the 120 s fed-back loop of closed_loop_test (seed 7, zoh_force,
// M b k F_offset free; tests/identification/closed_loop_test.cc prints it): least squares gives
// M +19 % at half window m = 2, +53 % at m = 10, and replacing the measured acceleration by the
// simulator's TRUE one through the same filter makes it WORSE (+60 % at m = 2, +95 % at m = 10):
// the bias is not the position noise in a (errors in variables, which attenuate M; at m = 10 its
// rms is 0.2 m/s^2, 1.2 N of M a against 17.8 N of force noise per sample) but the force noise
// fed back: every force sample inside the filter window of the equation at t_j has moved the
// true motion after it, and the window's hat-averaged acceleration contains that response. So a
// bias compensation from the stated noise levels cannot reach it without the controller's gain
// on each sensor (not a logged channel), and a smoother of the kinematics (RTS) does not remove
// it either (any interval estimate of a holds the response to the noise inside the interval):
// what is needed is an instrument independent of the noise inside the windows. The reference y_d
// is one, but weak (it hardly excites M); the regressors L samples earlier (instrument_lag) too,
// through only n columns. Here the instruments are every raw sample just before the windows:
//
//   z_j = (1, y_{j-L-l}, u_{j-L-l}, p1_{j-L-l}, p2_{j-L-l}; l = 0 ... K - 1),  centred, scaled,
//   L = m + 2 (sample kernel: the equation at j holds samples j-m-1 ... j+m+1),
//       2 m + 3 with zoh_force (its force average reaches j-2m-2 ... j+2m+2),
//
// white sensor noise at samples before the window is independent of the noise in e_j, and u_i
// depends on the noise up to sample i only (the controller is causal), so E[z_j e_j] = 0. The
// state just before the window predicts the motion inside it (the free response of the
// hydraulics and the mass); what the noise inside the window does to the motion is the part
// that is lost (the price against the Cramer-Rao bound). The first stage is the auxiliary model
// of Young's refined IV learned from the log: x_j ~ Pi^T z_j by least squares (the 4K + 1
// instruments against the n regressor columns), the instrument zh_j = Pi^T z_j. With 4K + 1 >>
// n instruments plain two-stage least squares is biased towards least squares (the first stage
// fits the noise of x: measured +1.4 ... +3.5 % in M at K = 16, growing with K); so Pi is
// cross-fitted: the rows of each continuous record are cut into 5 q blocks of near-equal length
// (q = max(1, round(rows / 10240)): about 2048 rows each on a long record), block k of the
// record in fold k mod 5, and the instruments of fold f come from Pi_{-f} fitted on the other
// folds (noise independent of fold f's but for the window-wide seams). Every fold thus holds a
// fifth of every record, and a record's folds do not depend on where it lies in the log; a
// record shorter than 5 blocks of the stencil's span has many seams, and its rows' first stage
// is then partly fitted on their own noise (towards least squares). With joints (log.h) a row is
// used only where its filter stencils and its instruments' samples (L + K - 1 before it) lie in
// one record, and the HAC blocks and their kernel stay within a record, as for least squares:
// rig.csv tiled twice gives rig.csv's estimate to many digits and errors 1 / sqrt(2) of its
// (DiscontinuityTest.PastSampleInstrumentsOverTheTiledRigLogAreTheRigsEstimate). Then, just
// identified,
//
//   theta = (sum_f Pi_{-f}^T Z_f^T J_f)^-1 sum_f Pi_{-f}^T Z_f^T (w F - w e0),
//   C = s^2 A^-1 (sum_j zh_j zh_j^T) A^-T,  A = sum_j zh_j J_j^T,  C_rob = A^-1 B A^-T
//
// with B the HAC of the scores zh_j e_j over filter windows (as below). Streamed: the
// sums over samples are formed twice (the first stage, then the scores), no N x n matrix is
// held. Measured on that loop (half window 2, zoh_force, K = 8; ClosedLoopTest.
// PastSampleInstrumentsOverSeeds, seeds 7, 100 ... 105, 200 ... 212; e9b9bcd): M 5.756 ...
// 6.049 kg, mean +0.61 %, spread 1.27 % = 1.05 x the rms robust standard error 1.21 %, 18 of 20
// holding 5.9; the reference IV on the first 7 +-0.52 kg. The bias is the nominal ra (10 % above
// the plant's) in the force average: with the plant's ra (BUMPLESS_PAST_RA=plant) the 20 give
// +0.15 % (the mean's standard error 0.28 %), 19 of 20. Seeds 200 ... 239
// (BUMPLESS_PAST_SEEDS=239): mean +0.41 %, spread 1.04 %, rms se 1.22 %, 39 of 40 holding 5.9.
// (Run from build/release/tests/identification: [ENV=...] ./closed_loop_test
// --gtest_filter='*PastSampleInstrumentsOverSeeds*'.) So the interval is
// honest here; the first 7 seeds alone (spread 1.90 %, holding 5.9 on 5) had made it look 1.5
// times too narrow. What 38f89da's harness ruled out as a cause, on the 40 seeds: the first stage's
// own estimation error (the generated-regressor effect: a delete-one-block jackknife over the
// 60 cross-fitting blocks, refitting every Pi_{-f} without the block, gives 1.25 % against the
// HAC's 1.22 %; the first stage of a is weak, R^2 0.09, but N = 1.2e5 rows make its
// concentration large against the 4K + 1 instruments), the cross-fitting itself (plain 2SLS on
// the whole-log Pi: spread 1.04 %, mean +0.47 %), a first stage fitted on another seed's log
// (independent of this log's noise: spread 1.10 %, 1.22 %), and, measured before on the first 7,
// the HAC bandwidth (7 ... 400 blocks: 1.18 ... 1.26 %). So M within 1 % is not reached per log: the floor of this
// instrument is about 1.2 % (standard error), against 0.46 % at the bound with the motion
// known; what is lost is the motion the noise inside the windows causes, which no instrument
// independent of that noise can predict.
//
// Multiple shooting (EstimateByShooting). The log is cut into segments of `segment_samples`
// samples; segment s has its own initial state x_s = (y, v, p1, p2) as a parameter block. Over
// a segment the 4-state model (PlantDerivative) is integrated with RK4, internal step h, the
// logged u held over each sampling period (ZOH). With spool dynamics in initial.valve (issue 17)
// the model is the 5- or 6-state plant and x_s carries the spool states (x_v[, dx_v/dt]), not
// measured: started from the spool driven by the logged u with the initial constants, tied by
// continuity with the std (1e-3, 1e-3 w_v); valve_bandwidth (and valve_damping) may then be
// free. Residuals, weighted by 1 / noise std:
//
//   output:      (y_meas,i - y(t_i)) / sigma_y,  (p_meas,i - p(t_i)) / sigma_p  (or F / sigma_F)
//   continuity:  w_c (x_{s+1} - Phi(x_s, theta)) / sigma_state,  sigma_state = (sigma_y,
//                sigma_y / dt, sigma_p, sigma_p), w_c = continuity_weight
//
// Free parameters are scaled theta_j = s_j theta~_j (s_j = |initial| or a typical value) and
// the states by (1 mm, 10 mm/s, 1 MPa, 1 MPa) so the normal equations are well conditioned;
// every free parameter has bounds (defaults documented in DefaultBounds()). The least-squares
// problem is solved segment by segment (src/segment_solver.h: Ceres' Levenberg-Marquardt
// iteration on J^T J and J^T r formed from each segment's own Jacobian, the step from a
// block-tridiagonal Cholesky of the states and the Schur complement on theta), so no Jacobian
// of the whole log is held: about 120 B per sample in all (a 1-hour 1 kHz log: 452 MB peak RSS,
// tests/apps/long_log_cli_test.cc), independent of num_threads in every bit.
//
// Uncertainty: covariance of the free parameters at the solution, the (theta, theta) block of
// C = (J^T J)^-1 in the weighted residuals (J over the free parameters and the segment states),
// multiplied by the residual variance estimate sigma^2 = 2 cost / (m - n) when
// scale_covariance_by_residual_variance (the weights are then only relative).
// 95 % CI = theta +- 1.96 sqrt(C_jj) (normal approximation, m - n >> 1). The marginal
// information matrix of the free parameters (Schur complement of the states),
//
//   I_theta = A_tt - A_ts A_ss^-1 A_st,   A = J^T J  (t: free parameters, s: segment states),
//
// is analysed first: if it is rank deficient, the parameters with a component > 0.3 in its null
// space are reported as not identifiable (status kNotIdentifiable; no CI for them). Otherwise
// C_theta = I_theta^-1, which is exactly the (theta, theta) block of A^-1 (block inversion):
// CovarianceAlgorithm::kSchurComplement (default) inverts it; kCeres runs ceres::Covariance
// (SuiteSparseQR on J) for the same block, the reference (about 4 s more on 1e5 samples; the
// tests compare the two).
//
// Robust interval (both methods). The covariance interval above assumes white, independent
// residuals and a model that is right; real residuals are neither (the model misses dynamics,
// the noise is coloured), and it is then too short. The robust interval is a HAC (heteroskedasticity
// and autocorrelation consistent, Newey-West) sandwich over residual blocks:
//
//   C_rob = I^-1 B I^-1,  B = T/(T - n) sum_{|l| <= S} (1 - |l| / (S + 1)) sum_b g_b g_{b+l}^T,
//   g_b = sum_{residuals r of block b} Jt_r^T res_r,   Jt = J_theta - J_s A_ss^-1 A_s,theta
//
// with I the marginal information of the free parameters (as above), res the weighted residuals
// at the solution, Jt the Jacobian with the segment states profiled out (the efficient score,
// so that the states' own uncertainty is accounted for), and the blocks: one shooting segment
// (its outputs and continuity residuals), or one filter window (2 m + 1 samples) of the
// equation-error method. With joints (log.h) each block lies within one continuous record, and
// the kernel's pairs g_b g_{b+l} and the bandwidth's AR(1) fit pair blocks of one record only
// (both methods), the records being independent runs: a log of two identical records has, at a
// fixed bandwidth, the robust standard errors of one record over sqrt(2) (times the ratio of
// the factors T / (T - n)), as the classical ones. The Bartlett
// bandwidth S (in blocks) is Andrews' (1991) AR(1) plug-in
// S = 1.1447 (alpha T)^(1/3) unless UncertaintyOptions::hac_bandwidth fixes it. It does not
// need the residual variance nor the sigmas, and it holds whatever the residuals' correlation
// within S blocks and under model error (it is the variance of the estimator that minimises
// the misfit: a quasi-maximum-likelihood sandwich). It is reported never narrower than the
// covariance interval (robust_std_error = max of the two); it is the interval the bench file,
// `bumpless commission` and its report use. Deterministic: no resampling, no seed.
//
// Window-consistency check (WindowCheck): the estimate is repeated on K disjoint windows of the
// log (same method and options, started from the full estimate, the full estimate's bounds)
// and Cochran's Q test asks whether they agree within their robust intervals. A record that is
// not stationary, or a model whose error depends on the operating point, fails it: its robust
// interval is then flagged on every parameter whose windows disagree (windows_agree = false;
// the tools print no robust interval there), since the record itself contradicts it.
//
// Intervals the windows contradict. The tools print no 95 % interval, covariance or robust,
// that the record's own windows contradict. The rule, for the whole record's interval [lo, hi]
// of a parameter and each window that the check compares on it (it resolves it, did not fail,
// stays inside the bounds), whose 95 % interval is x_w +- 1.96 s_w (s_w its robust error):
//   - the windows disagree on the parameter (Cochran's Q or the whole-against-pooled test
//     above): both of its intervals are contradicted, the parameter not being one constant over
//     the record; or
//   - [lo, hi] is disjoint from a window's interval: two 95 % intervals that share no value
//     cannot both hold one constant parameter, so the record contradicts the whole-record one.
// Disjointness, and not "the whole estimate outside a window's interval", because a window
// holds 1 / K of the samples: on a stationary record that the model fits, with s the whole
// record's standard error, a window's is about sqrt(K) s and x_w - x has the standard deviation
// sqrt(K - 1) s, so the whole estimate falls outside the window's interval by chance, with
// probability 2.4 % a window and parameter at K = 4 (32 % of the runs with 4 windows and 4
// parameters), while the two intervals are disjoint only beyond 1.96 (1 + sqrt(K)) s, a
// 3.4-sigma event at K = 4 (0.07 % a window and parameter, 1.1 % of such runs; 4.7 sigma at
// K = 2), rarer still with the robust interval's larger s. For the
// robust interval a disjoint window makes the windows disagree (windows_agree = false, in the
// check's message and the verdict: one rule for both columns). For the covariance interval,
// which assumes white residuals and is the shorter one where they are correlated, it is
// withheld alone (ci_contradicted), the robust interval, the verdict and the bench unchanged.
// The reason, with the windows' intervals, is in ci_contradicted / robust_ci_contradicted.
//
// Filter-window check (equation error, FilterCheck). The equation-error estimate is repeated
// with the Savitzky-Golay half window times EquationErrorOptions::filter_check_factor (default 4:
// m = 10 -> 40, the -3 dB frequency 72 -> about 18 Hz at 1 kHz) and each free parameter compared,
// |x_m - x_4m| <= z sqrt(s_m^2 + s_4m^2) (robust errors; z the normal quantile at
// 1 - 0.025 / n_free; the two estimates are positively correlated, so this errs towards
// "agree"). On an open-loop log with white sensor noise and a model that holds, every filter
// window estimates the same parameters (the filter is applied to both sides of the linear
// equation). It moves when the filtered equation is not consistent: sensor noise fed back
// through a closed loop (the zero-phase window around t_j reaches samples that already answer
// the noise in the force at t_j: measured on data/logs/rig.csv, M 8.01 kg at m = 10, 6.85 at 20,
// 5.43 at 40, truth 5.9, each with an interval of +-0.15 ... 1.1 kg that excludes the others'),
// the force sampled differently from the position (--zoh), errors in the filtered position
// (noise attenuating M) or dynamics the model lacks between the two bandwidths. The time windows
// cannot see such a bias (every window has it); the filter check can, and where it fails the
// parameter's robust interval is contradicted (filter_agree = false; the tools print none) and
// the verdict is "does not fit". A necessary check, not a sufficient one: two windows biased
// alike pass it.
//
// Force-sampling check (equation error with the sample kernel, SamplingCheck). The kernel
// (1, 4, 1) / 6 of differentiator.h takes the force between two samples as the line between
// them; in a loop that holds u over each logged interval (a controller at the log rate) the
// pressure rates jump at every sample and the force rings at the hydraulic frequency within the
// interval, so the hat average that the second difference of y measures is not the kernel's
// (sampled_force.h). The error is a sample-scale term proportional to the acceleration (the
// rate jump is about Kh dv), so it biases M and, through M g, F_offset; both sides of the
// equation pass the same Savitzky-Golay filter, so the bias does not depend on the window and
// the filter check cannot see it, nor can an instrument remove it (it is not noise: it is there
// without noise). Measured on the commissioning run without noise (8 s, 1 kHz ZOH loop;
// ./tests/identification/sampled_force_test prints it): M 4.631 kg by least squares and 4.632
// by the reference IV with the kernel (truth 5.9, -21.5 %), 5.899 with zoh_force; with the
// noise fed back on 120 s of the rig's loop the reference IV with the kernel gives 4.81 kg
// [4.30, 5.33] (closed_loop_test): the instrument removes the noise bias, not this one, which
// is not noise. So where the log allows the ZOH average (u, p1, p2, a static valve) and the kernel was
// used, the estimate is repeated with zoh_force and compared as in the filter check,
// |x_kernel - x_zoh| <= z sqrt(s_kernel^2 + s_zoh^2); a parameter that moves gets no robust
// interval (sampling_agree = false) and the verdict is "does not fit": the estimate depends on
// how the force moves between the samples, which the kernel assumes and the log does not say.
// The check cannot tell a ZOH loop at the log rate (zoh_force right) from a faster loop logged
// slower (the kernel right: +21 % in M with zoh_force on the 10 kHz loop logged at 1 kHz of
// equation_error_test): EquationErrorOptions::sampling_check = false for a log known to be of
// the latter kind. Conservative like the filter check (the two estimates share the noise).
//
// Intervals at a bound: both 95 % intervals are cut to the parameter's bounds (a mass interval
// never reaches below 0 with M >= 0), flagged by ci_clipped / robust_ci_clipped.
//
// Estimates at a bound: a free parameter that ends within 1e-6 of its scale of a bound is not
// identified (the optimum lies on or beyond the bound): status kAtBound, listed in at_bound.
//
// Fit and adequacy: per channel RMS = sqrt(mean(e^2)) [unit], NRMSE = RMS / std(measured) [-],
// fit % = 100 (1 - NRMSE), where e is the simulated/predicted minus the measured signal, and a
// residual whiteness test (ChannelFit: autocorrelation at lags 1 ... 20, from 2 m + 2 for the
// filtered equation-error residual, against 1.96 / sqrt(N), and the Ljung-Box Q against
// chi^2_20(0.95)). The verdict (Adequacy) is "the model fits this log" unless one of: the solver
// failed or did not converge; a parameter is not identifiable or at a bound; a channel's NRMSE
// exceeds UncertaintyOptions::max_nrmse (0.2) and so does its systematic part
// (ChannelFit::systematic_nrmse: a white residual is noise the model cannot predict, whatever its
// size relative to a channel with little motion), or the NRMSE exceeds 1; the windows or the filter windows disagree. Then it
// reads "the model does not fit this log: <reasons>" with a likely cause (wrong model class,
// units or sign, wrong g / orientation, no excitation, too short a log, non-stationary record,
// missing dynamics). Gravity: M g enters the load (g along the rod, extension upwards); a
// fitted F_offset within 25 % of -M g (g != 0), or of +-M g0 with g = 0, is warned about: the
// orientation assumption is probably wrong. IdentificationResult::trusted() = converged and
// fits: only such an estimate may become a bench.
//
// The library never prints (Ceres logging_type = SILENT; ceres::Covariance, which logs through
// glog on a rank-deficient Jacobian, is only called after the identifiability check passed).
// Estimates are bitwise reproducible (one thread by default); the covariance goes through a
// sparse factorisation (Eigen's SimplicialLDLT, or SuiteSparseQR and a possibly multi-threaded
// BLAS with kCeres) and is reproducible to rounding (~1e-15).
#pragma once

#include <cstddef>
#include <map>
#include <stop_token>
#include <string>
#include <string_view>
#include <vector>

#include <Eigen/Core>

#include "bumpless/core/params.h"
#include "bumpless/identification/differentiator.h"
#include "bumpless/identification/free_parameters.h"
#include "bumpless/identification/log.h"

namespace bumpless::identification {

/// Closed interval for one parameter [unit of the parameter].
struct Bounds {
  double lower = 0.0;
  double upper = 0.0;
};

/// Bounds used for a free parameter with none given: [initial / 100, 100 initial] for positive
/// parameters (M, b, k, V0, beta, ra, v_s; b and k from 0), [0, 1e4] N for F_C and F_S,
/// [-1e5, 1e5] N for F_offset, [initial / 4, 4 initial] Hz for valve_bandwidth and [0.1, 2] for
/// valve_damping.
Bounds DefaultBounds(std::string_view name, double initial);

enum class RobustLoss { kNone, kHuber, kCauchy };

/// How the covariance of the free parameters is computed (same matrix, see above).
enum class CovarianceAlgorithm {
  kSchurComplement,  // inverse of the marginal information matrix (default)
  kCeres,            // ceres::Covariance: SuiteSparseQR (shooting) or dense SVD (equation error)
};

/// The parameters EstimateMechanical can free: M, b, k, F_offset, F_C, F_S, v_s.
const std::vector<std::string_view>& EquationErrorParameters();
/// The parameters EstimateByShooting can free: M, k, b, F_C, F_S, v_s, F_offset, ra, beta, V0,
/// valve_bandwidth, valve_damping (the last two need spool dynamics in initial.valve).
const std::vector<std::string_view>& ShootingParameters();

/// Outcome of an estimation.
enum class IdentificationStatus {
  kConverged,        // solver converged, covariance computed
  kNoConvergence,    // iteration or time limit reached; estimates usable with care
  kNotIdentifiable,  // converged, but some parameters are not identifiable (listed)
  kAtBound,          // some free parameters ended at a bound: not identified (listed)
  kFailed,           // solver failure (non-finite cost, ...); estimates not usable
  kCancelled,        // a stop request (the options' `stop`) ended the estimation; no estimate
};
std::string_view ToString(IdentificationStatus s);

/// One parameter's estimate [unit in `unit`].
struct ParameterEstimate {
  std::string name;  // ForEachField key, e.g. "k"
  std::string unit;  // e.g. "N/m"
  bool free = false;
  double initial = 0.0;    // [unit]
  double value = 0.0;      // estimate (= initial when fixed) [unit]
  double std_error = 0.0;  // standard error, 0 if fixed or not identifiable [unit]
  double ci_lower = 0.0;   // 95 % CI lower end [unit]
  double ci_upper = 0.0;   // 95 % CI upper end [unit]
  bool identifiable = true;
  bool at_bound = false;  // the estimate sits on one of its bounds: not identified
  Bounds bounds;          // the bounds of a free parameter [unit]
  // Robust 95 % interval (HAC sandwich over residual blocks, see Uncertainty above), never
  // narrower than the classical one; 0 when not computed [unit].
  double robust_std_error = 0.0;
  double robust_ci_lower = 0.0;
  double robust_ci_upper = 0.0;
  // The window-consistency check: false when the estimates of the disjoint windows disagree on
  // this parameter (the robust interval is then contradicted by the record itself).
  bool windows_agree = true;
  // Why the record's windows contradict the covariance / the robust 95 % interval, with the
  // windows' intervals (see "Intervals the windows contradict" above; the tools then print none),
  // e.g. "disjoint from window 2's -238.8 [-243.82, -233.79] at 30.75-61.5 s"; "" where they do
  // not. robust_ci_contradicted is not empty exactly where windows_agree is false.
  std::string ci_contradicted;
  std::string robust_ci_contradicted;
  // The filter-window check (equation error): false when the estimate with the check's wider
  // filter window disagrees (the robust interval is then contradicted as well).
  bool filter_agree = true;
  // The force-sampling check (equation error with the sample kernel): false when the estimate
  // with the ZOH force average disagrees (the robust interval then depends on how the force
  // moves between samples, which the log does not say).
  bool sampling_agree = true;
  // An interval that reached past a bound is cut to it (ci_lower >= bounds.lower, ...): the end
  // at the bound is the bound, not the normal approximation, which does not hold there.
  bool ci_clipped = false;         // the covariance interval was cut
  bool robust_ci_clipped = false;  // the robust interval was cut
  bool has_robust() const { return robust_std_error > 0.0; }
};

/// Fit quality on one output channel.
struct ChannelFit {
  std::string name;  // "y", "p1", "p2", "F"
  std::string unit;  // SI unit
  std::size_t samples = 0;
  double rms = 0.0;          // sqrt(mean((model - measured)^2)) [unit]
  double nrmse = 0.0;        // rms / std(measured) [-]
  double fit_percent = 0.0;  // 100 (1 - nrmse) [%] (negative: worse than the mean)
  // Residual whiteness: autocorrelation rho_l of e = model - measured at lags
  // l = first_lag ... first_lag + lags - 1 against the 95 % bound 1.96 / sqrt(samples), and the
  // Ljung-Box statistic Q = N (N + 2) sum rho_l^2 / (N - l) against chi^2_lags(0.95). With
  // joints (records, log.h) the lag products stay within each record (each record's mean
  // removed) and the records' autocorrelations are pooled: rho_l = c_l / (c_0 q_l), with
  // q_l = P_l / (N - l) the pairs P_l at lag l inside the records as a fraction of one N-sample
  // record's; lag l's bound is then 1.96 / sqrt(N q_l) and its Ljung-Box term q_l rho_l^2 /
  // (N - l) (q_l = 1 for one record: the formulas above). So a joint neither adds the pair
  // products across it nor dilutes the records' correlation.
  int first_lag = 1;                   // [samples]
  int lags = 0;                        // lags tested (0: not tested) [-]
  double max_autocorrelation = 0.0;    // max |rho_l| [-]
  double autocorrelation_bound = 0.0;  // 1.96 / sqrt(N); with joints the last lag's [-]
  int lags_outside = 0;                // lags with |rho_l| above the bound [-]
  double ljung_box = 0.0;              // Q [-]
  double ljung_box_limit = 0.0;        // chi^2_lags(0.95) [-]
  bool white = true;                   // Q <= limit
  // The part of the residual that its own past predicts: R^2 = min(1, sum_l rho_l^2) (for an
  // AR residual e_i = sum_l phi_l e_{i-l} + w_i with small rho, R^2 = 1 - var w / var e ~ sum
  // rho_l^2; it over-states R^2 for larger rho, the safe side), and the NRMSE of that part,
  // systematic_nrmse = nrmse sqrt(R^2): the misfit that is not white noise [-].
  double predictable_fraction = 0.0;
  double systematic_nrmse = 0.0;
};

/// One window of the window-consistency check (or of a windowed long-log estimate).
struct WindowEstimate {
  std::size_t first = 0;  // first sample
  std::size_t last = 0;   // one past the last sample
  double t_begin = 0.0;   // [s]
  double t_end = 0.0;     // [s]
  IdentificationStatus status = IdentificationStatus::kFailed;
  std::vector<double> value;             // per free parameter, in result order [unit]
  std::vector<double> robust_std_error;  // [unit]
};

/// Do K disjoint windows of the log agree? Per free parameter j, with the estimates x_w of the
/// K_j windows that resolve it (a robust standard error s_w > 0; a window where the log does not
/// excite j, e.g. a hold, has no information on it and cannot contradict the others: it is
/// listed, not compared), Cochran's statistic
///   Q_j = sum_w (x_w - xbar)^2 / s_w^2,  xbar = sum_w x_w / s_w^2 / sum_w 1 / s_w^2,
/// is compared with the chi^2_{K_j-1} quantile at 1 - 0.05 / n_free (Bonferroni over the free
/// parameters, so that a stationary record that the model fits fails the check with about 5 %
/// probability). For K_j = 2 this is |x_1 - x_2| <= z sqrt(s_1^2 + s_2^2). A parameter that
/// fewer than 2 windows resolve is not checked (said in the message). A window whose solver
/// failed or did not converge fails the check. A window whose estimate lies outside the
/// parameter's bounds (a closed-form estimate, the instrumental variables', is not held in them)
/// has not identified it: its interval is so wide that it agrees with anything, so it is not
/// compared and the check is inconclusive (not consistent), naming the window. And the whole record's estimate x (robust error
/// s) must agree with the windows' pooled xbar: |x - xbar| <= z sqrt(s^2 + 1 / sum_w s_w^-2),
/// z the normal quantile at 1 - 0.025 / n_free (a model that misses dynamics can fit the whole
/// record with a value that no window supports: MTS 0A, b).
struct WindowCheck {
  int windows = 0;  // K (0: not run)
  std::vector<WindowEstimate> estimates;
  std::vector<std::string> names;  // the free parameters, in result order
  std::vector<double> q;           // Q_j [-] (0 when not checked)
  std::vector<double> q_limit;     // the chi^2_{K_j-1} quantile [-] (0 when not checked)
  std::vector<int> compared;       // K_j: the windows that resolve parameter j [-]
  bool consistent = true;          // every window usable, inside the bounds, every Q_j <= limit
  std::string message;             // e.g. "windows disagree on k (Q = 41.2 > 9.2), b"
};

/// The equation-error estimate repeated with a wider filter window (see the header).
struct FilterCheck {
  int half_window = 0;                   // the check's half window m' [-] (0: not run)
  std::vector<std::string> names;        // the free parameters, in result order
  std::vector<double> value;             // the estimates at m' [unit]
  std::vector<double> robust_std_error;  // at m' [unit]
  std::vector<double> limit;             // z sqrt(s_m^2 + s_m'^2) [unit] (0: not compared)
  bool consistent = true;                // every compared |x_m - x_m'| <= limit
  std::string message;  // e.g. "the estimate moves with the filter window (half window 10 ->
                        // 40): M 8.011 -> 5.434 kg (|d| 2.58 > 1.39)"
};

/// The equation-error estimate with the sample kernel repeated with zoh_force (see the header).
struct SamplingCheck {
  bool run = false;                      // the check ran
  std::vector<std::string> names;        // the free parameters, in result order
  std::vector<double> value;             // the estimates with zoh_force [unit]
  std::vector<double> robust_std_error;  // with zoh_force [unit]
  std::vector<double> limit;             // z sqrt(s^2 + s_zoh^2) [unit] (0: not compared)
  bool consistent = true;                // every compared |x - x_zoh| <= limit
  std::string message;  // e.g. "the estimate depends on the force between samples (sample
                        // kernel -> ZOH average): M 4.814 -> 6.089 kg (|d| 1.28 > 0.922)"
};

/// The verdict on the model's adequacy for this log (rules in the header above).
struct Adequacy {
  bool fits = false;
  std::string verdict;                // "the model fits this log" / "... does not fit ..."
  std::string hint;                   // the likely cause, when it does not fit
  std::vector<std::string> warnings;  // e.g. the gravity load moved into F_offset
};

/// The model's outputs at the solution, one value per log sample (shooting: each segment's
/// prediction from its estimated initial state, the logged u held over each period, so the
/// fit residual of sample i is fitted - measured). Channels the fit did not use are empty.
struct FittedOutputs {
  std::vector<double> y;   // [m]
  std::vector<double> p1;  // [Pa] (with pressures logged)
  std::vector<double> p2;  // [Pa]
  std::vector<double> F;   // [N] (without pressures: the logged force channel)
};

struct IdentificationResult {
  IdentificationStatus status = IdentificationStatus::kFailed;
  std::string message = "Estimate was not called.";
  std::vector<ParameterEstimate> parameters;  // the free ones first, in option order, then none
  // Correlation of the free parameters (rows and columns in `parameters` order): of the robust
  // (HAC) covariance when it was computed, else of the classical one; empty without a
  // covariance [1]. With the robust standard errors D (robust_std_error, else std_error),
  // D R D is the covariance the bench file records (`identify --out-bench`, [uncertainty]).
  Eigen::MatrixXd correlation;
  PlantParams plant;  // initial with the estimates substituted
  std::vector<ChannelFit> channels;
  FittedOutputs fitted;                       // EstimateByShooting only; empty otherwise
  std::vector<std::string> not_identifiable;  // names
  std::vector<std::string> at_bound;          // names of free parameters ended at a bound
  // Continuous records (log.h, "Discontinuities"): the joints found and given, the records
  // they cut the log into (one without joints), and whether the estimate is over the records
  // jointly (both methods: shooting's segments, equation error's filter stencils inside one
  // record); a result with joints and not split would get "does not fit".
  std::vector<Discontinuity> discontinuities;
  std::vector<LogRecord> records;
  bool records_split = false;
  WindowCheck window_check;
  FilterCheck filter_check;      // EstimateMechanical only
  SamplingCheck sampling_check;  // EstimateMechanical with the sample kernel only
  Adequacy adequacy;
  int hac_bandwidth = 0;           // Bartlett bandwidth of the robust interval
                                   // [residual blocks] (0: not computed)
  std::size_t hac_block = 0;       // samples per residual block of the HAC [-]
  std::string termination;         // Ceres termination type and message
  int iterations = 0;              // Ceres iterations (0: linear only)
  double solve_time = 0.0;         // wall time of the whole estimation [s]
  double initial_cost = 0.0;       // 1/2 sum r^2 at the start [-]
  double final_cost = 0.0;         // 1/2 sum r^2 at the end [-]
  double residual_variance = 0.0;  // 2 cost / (m - n) [-]
  std::size_t residuals = 0;       // m
  std::size_t samples_used = 0;    // log samples entering the fit

  /// An estimate was made (converged, not identifiable or not converged; not failed, not at a
  /// bound): the parameters and intervals are numbers. trusted() is the stricter test.
  bool ok() const {
    return status == IdentificationStatus::kConverged ||
           status == IdentificationStatus::kNotIdentifiable ||
           status == IdentificationStatus::kNoConvergence;
  }
  /// Converged, every free parameter identified (none at a bound) and the model fits the log:
  /// the estimate may become a bench.
  bool trusted() const { return status == IdentificationStatus::kConverged && adequacy.fits; }
  /// The estimate called `name`. @throws std::out_of_range.
  const ParameterEstimate& Parameter(std::string_view name) const;
  /// The channel called `name`. @throws std::out_of_range.
  const ChannelFit& Channel(std::string_view name) const;
  /// Multi-line summary: status, one line per free parameter with CI, one per channel.
  std::string BriefReport() const;
};

/// The robust interval, the window check and the adequacy verdict (both methods).
struct UncertaintyOptions {
  bool robust = true;       // compute the HAC interval
  int hac_bandwidth = 0;    // Bartlett bandwidth [blocks]; 0: automatic (Andrews 1991)
  int windows = 4;          // K disjoint windows of the consistency check; 0: no check
  double max_nrmse = 0.2;   // a channel whose NRMSE and systematic NRMSE are above it
                            // (or with NRMSE > 1) does not fit [-]
  int whiteness_lags = 20;  // lags of the whiteness test [-]
};

/// @throws FieldError "<prefix>.<field>: ..." (core/validation.h) if an option is invalid.
void Validate(const UncertaintyOptions& o, std::string_view prefix = "UncertaintyOptions");

/// Options of the equation-error method.
struct EquationErrorOptions {
  PlantParams initial;  // bench (S, g, v_t) and initial values
  /// Free parameters among M, b, k, F_offset, F_C, F_S, v_s.
  std::vector<std::string> free = DefaultEquationErrorFree();
  std::map<std::string, Bounds> bounds;  // for the nonlinear stage; default DefaultBounds
  bool static_equals_coulomb = false;    // impose F_S = F_C (F_S must then be fixed)
  DifferentiatorOptions differentiator;
  /// The logged u is the command held over each sample interval (the controller runs at the
  /// log's rate, zero-order hold): the force side is then its hat average over the interval
  /// from the samples and the pressure rates (no sampled-data bias in M; sampled_force.h).
  /// Needs u, p1, p2 and a static valve (LogError otherwise). Off: the sample-average kernel
  /// (differentiator.h), right for a log of a faster loop or of a continuous force.
  bool zoh_force = false;
  /// Not empty: instrumental variables (see the header) with the reference position y_d, one
  /// per log sample [m], as instrument: the estimate for a closed-loop log with noisy sensors.
  /// Needs every free parameter to enter linearly (v_s fixed) and no robust loss.
  std::vector<double> reference;
  /// > 0 (and no reference): instrumental variables with the measured regressors L samples
  /// earlier as instruments, z_j = x_{j-L} (see the header). Valid when the noise in x_{j-L}
  /// and in the state it reflects is independent of the equation error e_j, i.e. L beyond the
  /// filter windows: L >= 2 m + 3, or 4 m + 6 with zoh_force [samples].
  int instrument_lag = 0;
  /// > 0 (no reference, no instrument_lag): instrumental variables with the log's own raw
  /// samples before each equation's filter windows as instruments, this many lags of each of
  /// y, u (when logged), p1 and p2 (or F), the auxiliary model (first stage) cross-fitted over 5
  /// folds of the log (see the header, "Past-sample instruments") [-]. Use a short half window
  /// (2 or 3): the instrument is stronger the shorter the span it must clear.
  int past_instruments = 0;
  /// The filter-window check (see the header): the estimate repeated with the half window
  /// times this factor; 0: no check [-] (0 or >= 2).
  int filter_check_factor = 4;
  /// The force-sampling check (see the header): with zoh_force off, on a log that allows the
  /// ZOH average, the estimate repeated with it. false for a log of a loop faster than the log
  /// (u changes within a logged interval), where the sample kernel is right.
  bool sampling_check = true;
  /// Joints known to the caller: the first sample of each continuous record after the first
  /// (sorted, inside the log), besides those FindDiscontinuities finds (log.h). The estimate is
  /// over the records jointly: the filters run over the whole log, and a sample is a row of the
  /// regression only where its whole stencil (the filter windows, the ZOH average's and the
  /// instrument's) lies inside one record, so that no filter window crosses a joint; a record
  /// too short for one row is left out (LogRecord::used), and too few rows in all is a LogError
  /// naming the file, the rows and the records left out. The robust interval's blocks and its
  /// kernel stay within a record; the window check's windows are cut at the joints, the filter
  /// and force-sampling checks re-estimate over the same records.
  std::vector<std::size_t> joints;
  DiscontinuityOptions discontinuities;  // the detection (log.h)
  RobustLoss loss = RobustLoss::kNone;
  double loss_scale = 3.0;            // in units of the force residual std [-]
  int max_iterations = 100;           // [-]
  double function_tolerance = 1e-12;  // |dcost| / cost [-]
  double sigma_F = 1.0;               // force residual std for the weights [N]
  bool scale_covariance_by_residual_variance = true;
  CovarianceAlgorithm covariance = CovarianceAlgorithm::kSchurComplement;
  std::size_t min_samples_per_parameter = 20;  // [-]
  UncertaintyOptions uncertainty;
  /// A stop request ends the estimation at the solver's next iteration (or before the next
  /// window of the check) with kCancelled: Ctrl-C in Python, a cancelled commissioning.
  std::stop_token stop;
};

/// @throws FieldError "<prefix>.<field>: ..." if an option is invalid, the free parameters,
/// bounds and initial values included.
void Validate(const EquationErrorOptions& o, std::string_view prefix = "EquationErrorOptions");

/// The log checks EstimateMechanical makes before it solves (y, F or p1 and p2, the channels of
/// zoh_force, enough samples for the filter windows and the free parameters), for a caller that
/// checks its inputs before a longer job. @throws LogError naming what is missing.
void RequireEquationErrorLog(const Log& log, const EquationErrorOptions& options);

/// The first lag L of the past-sample instruments (see the header, "Past-sample instruments"):
/// m + 2, or 2 m + 3 with zoh_force; the instruments of the equation at j are the samples
/// j - L ... j - L - K + 1 [samples].
std::size_t PastInstrumentLag(const EquationErrorOptions& options);

/// The channels whose past samples are the instruments on `log`, e.g. "y, u, p1, p2" (u when
/// logged; F without pressures).
std::string PastInstrumentChannels(const Log& log);

/// Equation-error estimate of the mechanical parameters. Needs y and F or (p1, p2); not u.
/// @throws std::invalid_argument (options), LogError (log lacks a channel or samples).
IdentificationResult EstimateMechanical(const Log& log, const EquationErrorOptions& options);

/// Options of the multiple-shooting estimator.
struct ShootingOptions {
  PlantParams initial;  // bench and initial values
  /// Free parameters among M, k, b, F_C, F_S, v_s, F_offset, ra, beta, V0, and, with spool
  /// dynamics in initial.valve (off by default: static), valve_bandwidth and valve_damping.
  std::vector<std::string> free = DefaultShootingFree();
  std::map<std::string, Bounds> bounds;  // default DefaultBounds
  bool static_equals_coulomb = false;    // impose F_S = F_C (F_S must then be fixed)
  std::size_t segment_samples = 100;     // samples per shooting segment [-]
  double integration_step = 2.5e-4;      // RK4 step h; dt / h is rounded up to an integer; with
                                         // spool dynamics at most 0.5 / (2 pi f_v), f_v the upper
                                         // bound of valve_bandwidth when free (else its value) [s]
  double sigma_y = 1e-6;                 // position noise std [m]
  double sigma_p = 1e4;                  // pressure noise std [Pa]
  double sigma_F = 10.0;                 // force noise std, used without pressures [N]
  double continuity_weight = 100.0;      // w_c [-]
  /// Joints known to the caller: the first sample of each continuous record after the first
  /// (sorted, inside the log), besides those FindDiscontinuities finds (log.h). The log is
  /// estimated over its records jointly: no segment crosses a joint, and no continuity ties a
  /// record's last segment to the next record's first; a record shorter than 2 samples is left
  /// out.
  std::vector<std::size_t> joints;
  DiscontinuityOptions discontinuities;  // the detection (log.h)
  RobustLoss loss = RobustLoss::kNone;   // applied per output residual
  double loss_scale = 3.0;               // Huber/Cauchy scale in units of sigma [-]
  int max_iterations = 50;               // [-]
  double function_tolerance = 1e-10;     // |dcost| / cost [-]
  double max_solver_time = 1e6;          // [s]
  int num_threads = 1;                   // [-]
  bool scale_covariance_by_residual_variance = true;
  bool compute_covariance = true;
  CovarianceAlgorithm covariance = CovarianceAlgorithm::kSchurComplement;
  std::size_t min_samples_per_parameter = 50;  // [-]
  UncertaintyOptions uncertainty;
  /// A stop request ends the estimation at the solver's next iteration (or before the next
  /// window of the check) with kCancelled: Ctrl-C in Python, a cancelled commissioning.
  std::stop_token stop;
};

/// @throws FieldError "<prefix>.<field>: ..." if an option is invalid, the free parameters,
/// bounds, initial values and the valve model they need included.
void Validate(const ShootingOptions& o, std::string_view prefix = "ShootingOptions");

/// The log checks EstimateByShooting makes before it solves (F or p1 and p2, u, and
/// max(2 segment_samples, min_samples_per_parameter * free.size()) samples, and at most 400
/// RK4 steps of integration_step per sample: dt <= 0.1 s at the default step), for a caller
/// that checks its inputs before a longer job. @throws LogError naming what is missing.
void RequireShootingLog(const Log& log, const ShootingOptions& options);

/// Multiple-shooting estimate of the full model. Needs t, u, y and (p1, p2) or F.
/// @throws std::invalid_argument (options), LogError (log lacks a channel or samples).
IdentificationResult EstimateByShooting(const Log& log, const ShootingOptions& options);

}  // namespace bumpless::identification
