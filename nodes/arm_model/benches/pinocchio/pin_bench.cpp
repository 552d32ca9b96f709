// pin_bench: time Pinocchio's rigid-body algorithms on one arm of the pneumarm URDF.
//
// The URDF is loaded with pinocchio::urdf::buildModel (fixed base) and reduced to one
// arm with pinocchio::buildReducedModel: every joint that is not one of the arm's seven
// ({arm}_shoulder_rot ... {arm}_wrist_roll) is locked at zero / neutral, so the timed
// model is the 7-joint chain base_link -> {arm}_tool.
//
// Every quantity is timed on the same pre-drawn random states (q uniform within the URDF
// limits, v in [-2, 2] rad/s, a in [-5, 5] rad/s^2), cycling through --states of them so
// that no call sees a cached input. The calls are split into --batches batches; the
// batches of all quantities are interleaved (round robin) so that slow drifts of the
// machine hit every quantity alike. Reported: the median over batches of ns per call
// (also min and max).
//
// Usage: pin_bench URDF            [--arm left|right] [--iters N] [--batches B]
//        pin_bench --model-text FILE [--states S] [--seed K] [--label TEXT] [--json]
//                                    [--verify N]
//
// --model-text FILE loads the full (unreduced) model from a Pinocchio text archive, as
// written by Python's pinocchio.buildModelFromUrdf(URDF).saveToText(FILE), instead of
// parsing the URDF. Builds compiled with -DPIN_BENCH_NO_URDF (the -march=native one, see
// run.sh and README.md) have only this input: they link none of the wheel's Pinocchio
// libraries, so their Eigen settings need not match the wheel's.
//
// --verify N prints, instead of timing, the results of the first N states as JSON (one
// object per line) so that run.sh can check this build against Pinocchio's Python
// bindings: a build whose Eigen/ABI settings do not match the wheel's libraries shows up
// there rather than as plausible-looking timings.

// Pinocchio 4 gathers Model and Data in multibody.hpp (multibody/model.hpp and
// multibody/data.hpp only remain under include/pinocchio/deprecated).
#if __has_include(<pinocchio/multibody.hpp>)
  #include <pinocchio/multibody.hpp>
#else
  #include <pinocchio/multibody/data.hpp>
  #include <pinocchio/multibody/model.hpp>
#endif
#include <pinocchio/algorithm/crba.hpp>
#include <pinocchio/algorithm/frames.hpp>
#include <pinocchio/algorithm/joint-configuration.hpp>
#include <pinocchio/algorithm/kinematics.hpp>
#include <pinocchio/algorithm/model.hpp>
#include <pinocchio/algorithm/rnea.hpp>
#if __has_include(<pinocchio/serialization.hpp>)
  #include <pinocchio/serialization.hpp>
#else
  #include <pinocchio/serialization/model.hpp>
#endif
#ifndef PIN_BENCH_NO_URDF
  #include <pinocchio/parsers/urdf.hpp>
#endif

#include <algorithm>
#include <chrono>
#include <cstdio>
#include <cstdlib>
#include <cmath>
#include <iostream>
#include <random>
#include <sstream>
#include <stdexcept>
#include <string>
#include <vector>

namespace {

const char * const kJointSuffixes[7] = {
  "shoulder_rot", "shoulder_bend", "shoulder_roll", "elbow_bend",
  "elbow_roll",   "wrist_bend",    "wrist_roll"};

// Keep the optimiser from dropping a call whose results are never read.
template<typename T>
inline void escape(T & obj)
{
  asm volatile("" : : "g"(&obj) : "memory");
}

struct Options
{
  std::string urdf;
  std::string model_text;
  std::string arm = "left";
  long iters = 1000000;
  int batches = 31;
  int states = 1024;
  unsigned long seed = 42;
  std::string label;
  bool json = false;
  int verify = 0; // > 0: print that many states' results as JSON instead of timing
};

[[noreturn]] void usage(const std::string & msg)
{
  std::cerr << "pin_bench: " << msg << "\n"
            << "usage: pin_bench (URDF | --model-text FILE) [--arm left|right] [--iters N] "
               "[--batches B] [--states S] [--seed K] [--label TEXT] [--json] [--verify N]\n";
  std::exit(2);
}

Options parse(int argc, char ** argv)
{
  Options o;
  for (int i = 1; i < argc; ++i)
  {
    const std::string a = argv[i];
    auto next = [&]() -> std::string {
      if (i + 1 >= argc)
        usage("missing value after " + a);
      return argv[++i];
    };
    try
    {
      if (a == "--arm")
        o.arm = next();
      else if (a == "--iters")
        o.iters = std::stol(next());
      else if (a == "--batches")
        o.batches = std::stoi(next());
      else if (a == "--states")
        o.states = std::stoi(next());
      else if (a == "--seed")
        o.seed = std::stoul(next());
      else if (a == "--label")
        o.label = next();
      else if (a == "--json")
        o.json = true;
      else if (a == "--model-text")
        o.model_text = next();
      else if (a == "--verify")
        o.verify = std::stoi(next());
      else if (a == "-h" || a == "--help")
        usage("help");
      else if (!a.empty() && a[0] == '-')
        usage("unknown option " + a);
      else if (o.urdf.empty())
        o.urdf = a;
      else
        usage("more than one URDF given");
    }
    catch (const std::logic_error &)
    {
      usage("bad number after " + a);
    }
  }
  if (o.urdf.empty() == o.model_text.empty())
    usage("give either a URDF or --model-text FILE");
#ifdef PIN_BENCH_NO_URDF
  if (!o.urdf.empty())
    usage("this build has no URDF parser (PIN_BENCH_NO_URDF): use --model-text FILE");
#endif
  if (o.arm != "left" && o.arm != "right")
    usage("--arm must be left or right");
  if (o.iters < 1 || o.batches < 1 || o.states < 1)
    usage("--iters, --batches and --states must be positive");
  return o;
}

std::string json_escape(const std::string & s)
{
  std::string out;
  for (char c : s)
  {
    if (c == '"' || c == '\\')
      out += '\\';
    if (static_cast<unsigned char>(c) < 0x20)
      continue;
    out += c;
  }
  return out;
}

struct Result
{
  std::string name;
  std::string what;
  std::vector<double> ns_per_call; // one per batch
  double median() const
  {
    std::vector<double> s = ns_per_call;
    std::sort(s.begin(), s.end());
    const size_t n = s.size();
    return n % 2 ? s[n / 2] : 0.5 * (s[n / 2 - 1] + s[n / 2]);
  }
  double min() const { return *std::min_element(ns_per_call.begin(), ns_per_call.end()); }
  double max() const { return *std::max_element(ns_per_call.begin(), ns_per_call.end()); }
};

// ns per call of f over n calls, cycling through the states from index start.
template<typename F>
double time_batch(F & f, size_t start, long n, size_t n_states)
{
  size_t k = start;
  const auto t0 = std::chrono::steady_clock::now();
  for (long i = 0; i < n; ++i)
  {
    f(k);
    if (++k == n_states)
      k = 0;
  }
  const auto t1 = std::chrono::steady_clock::now();
  return std::chrono::duration<double, std::nano>(t1 - t0).count() / (double)n;
}

} // namespace

int main(int argc, char ** argv)
{
  const Options opt = parse(argc, argv);
  using namespace pinocchio;

  // ---- model ---------------------------------------------------------------------------
  Model full;
  const std::string source = opt.urdf.empty() ? opt.model_text : opt.urdf;
  try
  {
    if (!opt.model_text.empty())
      full.loadFromText(opt.model_text);
#ifndef PIN_BENCH_NO_URDF
    else
      pinocchio::urdf::buildModel(opt.urdf, full); // fixed base
#endif
  }
  catch (const std::exception & e)
  {
    std::cerr << "pin_bench: cannot load the model from '" << source << "': " << e.what()
              << "\n";
    return 1;
  }

  std::vector<std::string> arm_joints;
  for (const char * s : kJointSuffixes)
    arm_joints.push_back(opt.arm + "_" + s);
  for (const auto & name : arm_joints)
  {
    if (!full.existJointName(name))
    {
      std::cerr << "pin_bench: joint '" << name << "' is not in the URDF\n";
      return 1;
    }
  }

  // Lock every joint that is not one of the arm's seven (for the pneumarm URDF: the
  // other arm's seven) at zero angle / neutral.
  Eigen::VectorXd q_ref = neutral(full);
  std::vector<JointIndex> locked;
  for (JointIndex j = 1; j < (JointIndex)full.njoints; ++j)
  {
    if (std::find(arm_joints.begin(), arm_joints.end(), full.names[j]) == arm_joints.end())
      locked.push_back(j);
  }
  Model model;
  buildReducedModel(full, locked, q_ref, model);
  model.gravity.linear(Eigen::Vector3d(0.0, 0.0, -9.81));
  if (model.nv != 7 || model.nq != 7)
  {
    std::cerr << "pin_bench: the model reduced to the " << opt.arm << " arm has nq=" << model.nq
              << " nv=" << model.nv << ", expected 7 revolute joints\n";
    return 1;
  }
  const std::string tool = opt.arm + "_tool";
  if (!model.existFrame(tool, BODY))
  {
    std::cerr << "pin_bench: link '" << tool << "' is not in the URDF\n";
    return 1;
  }
  const FrameIndex tool_id = model.getFrameId(tool, BODY);
  Data data(model);

  // ---- states --------------------------------------------------------------------------
  std::mt19937_64 rng(opt.seed);
  std::vector<Eigen::VectorXd> qs, vs, as;
  for (int s = 0; s < opt.states; ++s)
  {
    Eigen::VectorXd q(7), v(7), a(7);
    for (int i = 0; i < 7; ++i)
    {
      double lo = model.lowerPositionLimit[i], hi = model.upperPositionLimit[i];
      if (!(std::isfinite(lo) && std::isfinite(hi) && lo < hi))
        lo = -3.14159, hi = 3.14159;
      q[i] = std::uniform_real_distribution<double>(lo, hi)(rng);
      v[i] = std::uniform_real_distribution<double>(-2.0, 2.0)(rng);
      a[i] = std::uniform_real_distribution<double>(-5.0, 5.0)(rng);
    }
    qs.push_back(q);
    vs.push_back(v);
    as.push_back(a);
  }
  Data::Matrix6x J = Data::Matrix6x::Zero(6, model.nv);

  if (opt.verify > 0)
  {
    auto vec = [](std::ostream & os, const Eigen::VectorXd & x) {
      os << "[";
      for (Eigen::Index i = 0; i < x.size(); ++i)
        os << (i ? ", " : "") << x[i];
      os << "]";
    };
    auto mat = [&](std::ostream & os, const Eigen::MatrixXd & m) {
      os << "[";
      for (Eigen::Index r = 0; r < m.rows(); ++r)
      {
        os << (r ? ", " : "");
        vec(os, m.row(r).transpose());
      }
      os << "]";
    };
    for (int s = 0; s < std::min(opt.verify, opt.states); ++s)
    {
      std::ostringstream os;
      os.precision(17);
      os << "{\"q\": ";
      vec(os, qs[s]);
      os << ", \"v\": ";
      vec(os, vs[s]);
      os << ", \"a\": ";
      vec(os, as[s]);
      forwardKinematics(model, data, qs[s]);
      updateFramePlacement(model, data, tool_id);
      os << ", \"tool_translation\": ";
      vec(os, data.oMf[tool_id].translation());
      os << ", \"tool_rotation\": ";
      mat(os, data.oMf[tool_id].rotation());
      J.setZero();
      computeFrameJacobian(model, data, qs[s], tool_id, LOCAL_WORLD_ALIGNED, J);
      os << ", \"jacobian\": ";
      mat(os, J);
      crba(model, data, qs[s]);
      Eigen::MatrixXd M = data.M; // crba fills the upper triangle only
      for (Eigen::Index r = 0; r < M.rows(); ++r)
        for (Eigen::Index c = 0; c < r; ++c)
          M(r, c) = M(c, r);
      os << ", \"mass_matrix\": ";
      mat(os, M);
      os << ", \"gravity_torque\": ";
      vec(os, computeGeneralizedGravity(model, data, qs[s]));
      os << ", \"rnea\": ";
      vec(os, rnea(model, data, qs[s], vs[s], as[s]));
      os << ", \"nle\": ";
      vec(os, nonLinearEffects(model, data, qs[s], vs[s]));
      os << "}\n";
      std::cout << os.str();
    }
    return 0;
  }

  // ---- quantities ----------------------------------------------------------------------
  // Each quantity is a lambda taking a state index; time_batch is a template, so the call
  // is inlined into the timing loop (no std::function indirection in what is measured).
  auto fk = [&](size_t k) {
    forwardKinematics(model, data, qs[k]);
    updateFramePlacement(model, data, tool_id);
    escape(data.oMf[tool_id]);
  };
  auto jac = [&](size_t k) {
    computeFrameJacobian(model, data, qs[k], tool_id, LOCAL_WORLD_ALIGNED, J);
    escape(J);
  };
  auto mass = [&](size_t k) {
    crba(model, data, qs[k]);
    escape(data.M);
  };
  auto grav = [&](size_t k) {
    computeGeneralizedGravity(model, data, qs[k]);
    escape(data.g);
  };
  auto inv = [&](size_t k) {
    rnea(model, data, qs[k], vs[k], as[k]);
    escape(data.tau);
  };
  auto nle = [&](size_t k) {
    nonLinearEffects(model, data, qs[k], vs[k]);
    escape(data.nle);
  };

  std::vector<Result> results = {
    {"fk_tool_pose", "forwardKinematics(q) + updateFramePlacement(tool)", {}},
    {"jacobian_tool_lwa",
     "computeFrameJacobian(q, tool, LOCAL_WORLD_ALIGNED); includes its own FK pass", {}},
    {"crba", "crba(q): mass matrix, upper triangle only", {}},
    {"gravity", "computeGeneralizedGravity(q)", {}},
    {"rnea", "rnea(q, v, a)", {}},
    {"nle", "nonLinearEffects(q, v): Coriolis/centrifugal + gravity", {}},
  };

  const long per_batch = std::max(1L, opt.iters / opt.batches);
  const size_t n_states = (size_t)opt.states;
  size_t cursor = 0;
  // One round = one batch of every quantity; round -1 is a warm-up and is not recorded.
  for (int batch = -1; batch < opt.batches; ++batch)
  {
    const double t[6] = {
      time_batch(fk, cursor, per_batch, n_states),   time_batch(jac, cursor, per_batch, n_states),
      time_batch(mass, cursor, per_batch, n_states), time_batch(grav, cursor, per_batch, n_states),
      time_batch(inv, cursor, per_batch, n_states),  time_batch(nle, cursor, per_batch, n_states)};
    if (batch >= 0)
      for (size_t n = 0; n < results.size(); ++n)
        results[n].ns_per_call.push_back(t[n]);
    cursor = (cursor + (size_t)per_batch) % n_states;
  }

  // ---- report --------------------------------------------------------------------------
  if (opt.json)
  {
    std::ostringstream os;
    os.precision(6);
    os << std::fixed;
    os << "{\"label\": \"" << json_escape(opt.label) << "\", \"model_source\": \""
       << json_escape(source) << "\", \"arm\": \"" << opt.arm << "\", \"tool_frame\": \""
       << tool << "\", \"pinocchio_version\": \"" << PINOCCHIO_VERSION
       << "\", \"eigen_version\": \"" << EIGEN_WORLD_VERSION << "." << EIGEN_MAJOR_VERSION << "."
       << EIGEN_MINOR_VERSION << "\", \"simd\": \"" << Eigen::SimdInstructionSetsInUse()
       << "\", \"calls_per_batch\": " << per_batch << ", \"batches\": " << opt.batches
       << ", \"states\": " << opt.states << ", \"results\": {";
    for (size_t n = 0; n < results.size(); ++n)
    {
      const auto & r = results[n];
      os << (n ? ", " : "") << "\"" << r.name << "\": {\"median_ns\": " << r.median()
         << ", \"min_ns\": " << r.min() << ", \"max_ns\": " << r.max() << ", \"what\": \""
         << json_escape(r.what) << "\"}";
    }
    os << "}}\n";
    std::cout << os.str();
  }
  else
  {
    std::printf(
      "# pin_bench %s arm=%s pinocchio=%s eigen=%d.%d.%d simd=[%s] batches=%d calls/batch=%ld "
      "states=%d\n",
      opt.label.c_str(), opt.arm.c_str(), PINOCCHIO_VERSION, EIGEN_WORLD_VERSION,
      EIGEN_MAJOR_VERSION, EIGEN_MINOR_VERSION, Eigen::SimdInstructionSetsInUse(), opt.batches,
      per_batch, opt.states);
    for (const auto & r : results)
      std::printf("%s %.1f\n", r.name.c_str(), r.median());
  }
  return 0;
}
