// Plant parameters of a double-rod cylinder driven by a servo-valve against a flexible load.
//
// DESIGN.md section 1. Every field is SI; the unit is in its comment. The defaults are the
// paper's bench (Table A1) completed by the documented assumptions of DESIGN.md section 1
// (see data/README.md for the source of each value).
//
//   symbol    field      unit                 meaning
//   M         M          kg                   moving mass (piston, rod, load interface)
//   b         b          N s/m                viscous friction
//   k         k          N/m                  load stiffness (y measured from mid-stroke)
//   g         g          m/s^2                gravity component along the rod axis (extension up)
//   F_off     F_offset   N                    constant load force opposing extension (preload)
//   F_C       F_C        N                    Coulomb friction level
//   F_S       F_S        N                    static (breakaway) friction level
//   v_s       v_s        m/s                  Stribeck velocity
//   v_t       v_t        m/s                  smoothing velocity of tanh(v / v_t)
//   S         S          m^2                  piston annulus area (same on both sides)
//   l         stroke     m                    total stroke, |y| <= l / 2
//   V0        V0         m^3                  chamber + line volume at mid-stroke
//   beta      beta       Pa                   effective bulk modulus
//   pP, pT    pP, pT     Pa                   supply and tank pressures
//   ra        ra         m^3 s^-1 V^-1 Pa^-1/2  lumped valve flow gain r * alpha
//   u_max     u_max      V                    valve input range, u in [-u_max, u_max]
//   p_reg     p_reg      Pa                   signed-square-root regularisation width
//   -         valve      -                    spool dynamics: static, first or second order
//   f_v       valve_bandwidth  Hz             first order: corner frequency 1 / (2 pi tau_v);
//                                             second order: natural frequency (the -90 deg point)
//   zeta_v    valve_damping    1              second-order damping ratio
//
// PlantParamsT is a template on the scalar so that identification can make any field an
// automatic-differentiation variable; everything else uses PlantParams (double).
#pragma once

#include <array>
#include <cmath>
#include <cstddef>
#include <numbers>
#include <string>
#include <string_view>

namespace bumpless {

/// Piston annulus area of a double-rod cylinder, S = pi/4 (D^2 - d^2) [m^2], from the piston
/// (bore) diameter D and the rod diameter d [m] (a bench file's piston_diameter, rod_diameter).
constexpr double AnnulusArea(double piston_diameter, double rod_diameter) {
  return std::numbers::pi / 4.0 * (piston_diameter * piston_diameter - rod_diameter * rod_diameter);
}

/// Lumped flow gain of a valve from its rating, ra = Q_rated / (u_max sqrt(dp_rated / 2))
/// [m^3 s^-1 V^-1 Pa^-1/2]: rated flow Q_rated [m^3/s] at the rated total pressure drop
/// dp_rated [Pa], split equally over the two metering edges at full opening (DESIGN.md
/// section 1), and full command u_max [V] (a bench file's rated_flow, rated_drop).
inline double ValveGainFromRating(double rated_flow, double rated_drop, double u_max) {
  return rated_flow / (u_max * std::sqrt(rated_drop / 2.0));
}

/// Piston area of the default bench: 50 mm piston, 30 mm rod, double rod [m^2].
inline constexpr double kDefaultPistonArea = AnnulusArea(0.050, 0.030);

/// Rating of the default bench's valve: 38 L/min [m^3/s] at 70 bar total drop [Pa].
inline constexpr double kDefaultRatedFlow = 38.0 / 60000.0;
inline constexpr double kDefaultRatedDrop = 70e5;

/// Valve gain of the default bench, ValveGainFromRating(kDefaultRatedFlow, kDefaultRatedDrop,
/// 10 V) = 3.3853e-8 m^3 s^-1 V^-1 Pa^-1/2, written with sqrt(35e5 Pa) as the correctly rounded
/// literal because std::sqrt is not constexpr in C++20; plant_test checks that both are the same
/// double, so that a bench file giving the rating reproduces it exactly.
inline constexpr double kDefaultValveGain = kDefaultRatedFlow / (10.0 * 1870.828693386970686);

/// Servo-valve spool dynamics (DESIGN.md section 11), in the normalised spool position
/// x_v = (spool stroke) / (full stroke), the flow opening saturated at |x_v| = 1:
///   kStatic       x_v = u / u_max (the paper's assumption; the default)
///   kFirstOrder   dx_v/dt = w_v (u / u_max - x_v),                       w_v = 2 pi f_v
///   kSecondOrder  d2x_v/dt2 = w_v^2 (u / u_max - x_v) - 2 zeta_v w_v dx_v/dt
/// The value is the number of valve states the plant state carries (plant.h).
enum class ValveModel : int { kStatic = 0, kFirstOrder = 1, kSecondOrder = 2 };

/// Number of spool states of a valve model: 0, 1 (x_v) or 2 (x_v, dx_v/dt).
constexpr int ValveStateCount(ValveModel m) {
  return static_cast<int>(m);
}

/// Stable names at the file boundary: "static", "first_order", "second_order".
std::string_view ToString(ValveModel m);

/// Default valve class (data/README.md): a two-stage flow-control servovalve of the bench's
/// rating, 38 L/min at 35 bar per land (e.g. Moog 772 series, 0-100 % step response 4 ms).
/// A second-order spool with zeta = 0.7 first reaches 100 % at
/// t = (pi - acos(zeta)) / (w_v sqrt(1 - zeta^2)); 4 ms gives f_v = 131 Hz [Hz].
inline constexpr double kDefaultValveBandwidth = 131.0;
inline constexpr double kDefaultValveDamping = 0.7;  // [1]

template <typename T>
struct PlantParamsT {
  // Load.
  T M = T(5.9);         // moving mass [kg]
  T b = T(100.0);       // viscous friction coefficient [N s/m]
  T k = T(1000.0);      // load stiffness [N/m]
  T g = T(9.81);        // gravity along the rod axis, extension upwards [m/s^2]
  T F_offset = T(0.0);  // constant load force opposing extension [N]
  // Tustin/Stribeck friction h(v); off while F_C = F_S = 0.
  T F_C = T(0.0);   // Coulomb friction level [N]
  T F_S = T(0.0);   // static (breakaway) friction level [N]
  T v_s = T(0.01);  // Stribeck velocity [m/s]
  T v_t = T(1e-3);  // tanh smoothing velocity [m/s]
  // Cylinder.
  T S = T(kDefaultPistonArea);  // piston annulus area [m^2]
  T stroke = T(0.33);           // total stroke l, |y| <= l/2 [m]
  T V0 = T(2.169e-4);           // chamber volume at mid-stroke [m^3]
  // Fluid and supply.
  T beta = T(1.0e9);  // effective bulk modulus [Pa]
  T pP = T(210e5);    // supply pressure [Pa]
  T pT = T(1e5);      // tank pressure [Pa]
  // Valve (and interface block).
  T ra = T(kDefaultValveGain);  // lumped flow gain r * alpha [m^3 s^-1 V^-1 Pa^-1/2]
  T u_max = T(10.0);            // valve input limit [V]
  T p_reg = T(1e3);             // signed-square-root linear region half-width [Pa]
  // Spool dynamics (static by default: the constants below are then unused).
  ValveModel valve = ValveModel::kStatic;
  T valve_bandwidth = T(kDefaultValveBandwidth);  // f_v, see ValveModel [Hz]
  T valve_damping = T(kDefaultValveDamping);      // zeta_v, second order only [1]
};

using PlantParams = PlantParamsT<double>;

/// Calls `f(name, field, unit)` for every scalar field, in declaration order. The names are
/// the configuration keys and the identification parameter names; there is no other list.
/// (`valve`, the one non-scalar field, is named "valve" at the file boundary.)
template <typename Params, typename F>
constexpr void ForEachField(Params& p, F&& f) {
  f("M", p.M, "kg");
  f("b", p.b, "N s/m");
  f("k", p.k, "N/m");
  f("g", p.g, "m/s^2");
  f("F_offset", p.F_offset, "N");
  f("F_C", p.F_C, "N");
  f("F_S", p.F_S, "N");
  f("v_s", p.v_s, "m/s");
  f("v_t", p.v_t, "m/s");
  f("S", p.S, "m^2");
  f("stroke", p.stroke, "m");
  f("V0", p.V0, "m^3");
  f("beta", p.beta, "Pa");
  f("pP", p.pP, "Pa");
  f("pT", p.pT, "Pa");
  f("ra", p.ra, "m^3 s^-1 V^-1 Pa^-1/2");
  f("u_max", p.u_max, "V");
  f("p_reg", p.p_reg, "Pa");
  f("valve_bandwidth", p.valve_bandwidth, "Hz");
  f("valve_damping", p.valve_damping, "1");
}

/// Number of scalar fields ForEachField visits.
inline constexpr std::size_t kPlantFieldCount = [] {
  PlantParams p;
  std::size_t n = 0;
  ForEachField(p, [&n](std::string_view, double&, std::string_view) { ++n; });
  return n;
}();

/// The same parameters on another scalar type (e.g. a Ceres Jet with zero derivative part):
/// every field ForEachField visits, paired by its visiting order, and `valve`.
template <typename T>
PlantParamsT<T> CastParams(const PlantParams& p) {
  std::array<double, kPlantFieldCount> values{};
  std::size_t i = 0;
  ForEachField(p, [&](std::string_view, const double& x, std::string_view) { values[i++] = x; });
  PlantParamsT<T> out;
  i = 0;
  ForEachField(out, [&](std::string_view, T& x, std::string_view) { x = T(values[i++]); });
  out.valve = p.valve;
  return out;
}

/// Throws std::invalid_argument naming the field and the violated constraint, e.g.
/// "plant.M: must be > 0 kg (got -1)". `prefix` names the owner in the message.
/// Checks: positivity of M, S, stroke, V0, beta, ra, u_max, p_reg, v_s, v_t; b, k, F_C, F_S >= 0;
/// F_S >= F_C; pP > pT >= 0; finite g and F_offset; both chambers keep a positive volume over
/// the whole stroke (V0 > S l / 2); valve_bandwidth, valve_damping > 0 (checked whatever the
/// valve model, so that a file cannot carry an invalid value that a later model would use).
void Validate(const PlantParams& p, std::string_view prefix = "plant");

/// The default bench of DESIGN.md section 1.
inline PlantParams DefaultPlant() {
  return PlantParams{};
}

}  // namespace bumpless
