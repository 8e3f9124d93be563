// The ipopt backend (docs/design.md §4): the Cholesky-slack NLP.
//
// Every block M_k(x) ⪯ −ε I becomes, with a lower-triangular L_k of free variables,
//
//   g_k,rc(x, L) = M_k(x)_rc + ε δ_rc + Σ_{j<=c} L_k,rj L_k,cj = 0      for every r >= c,
//
// i.e. M_k(x) + ε I + L_k L_kᵀ = 0, which holds iff M_k(x) ⪯ −ε I. Objective cᵀx.
//
// Derivatives are exact and sparse:
//   ∂g_rc/∂x_j  = F_kj,rc (+ x_b F_kab,rc for a bilinear term x_a x_b)
//   ∂g_rc/∂L_rj = L_cj, ∂g_rc/∂L_cj = L_rj (j <= c; 2 L_rj on the diagonal r = c)
//   ∂²g_rc/∂L_rj∂L_cj = 1 (2 on the diagonal), ∂²g_rc/∂x_a∂x_b = F_kab,rc (2F for a = b).
// So the Hessian of the Lagrangian couples only entries of the same column of the same L_k,
// plus the α–P pairs of max-alpha; the objective is linear and adds nothing. Nothing here is
// dense in (variables × variables): the KKT matrix Ipopt factorises has the arrowhead shape of
// §4 (P couples every block, W_i only its own), and its size grows linearly with the rules.
//
// The diagonal entries of every L_k are bounded below by 0, so that Ipopt's barrier is the
// SDP's log-det barrier (get_bounds_info), and a returned optimum is accepted only when the
// block multipliers are positive semidefinite (check_dual): the NLP is not convex and has
// stationary points that are not LMI optima. mu_strategy is monotone by default, measured
// better than adaptive on this formulation (IpoptOptions::mu_strategy; the measurements are at
// mu_strategy_name).

#include "../backends.hpp"
#include "../plugin_abi.hpp"
#include "tsobs/synth/lmi.hpp"

#include <IpIpoptApplication.hpp>
#include <IpSolveStatistics.hpp>
#include <IpTNLP.hpp>

#include <limits>

#include <Eigen/Eigenvalues>

#include <dlfcn.h>

#include <algorithm>
#include <chrono>
#include <cstdio>
#include <cmath>
#include <map>
#include <stdexcept>
#include <string>
#include <vector>

namespace tsobs::synth {

namespace {

using Ipopt::Index;
using Ipopt::Number;
using Clock = std::chrono::steady_clock;

// Restarts after a spurious stationary point (see solve()); one has always sufficed so far.
constexpr int kMaxAttempts = 3;

// Measured on 60 random problems (n = 4, p = 1, r = 2..8, the five condition/objective pairs,
// bounds 100, compared with CSDP and SDPA): with the bounds L_jj >= 0 and Ipopt's default
// parameters, adaptive stopped at a non-optimal point four times and took up to 1107
// iterations where monotone took 131; monotone was off once (caught by the multiplier check).
// With the μ decrease below and the check, monotone matches the references to <= 1.5e-6 on
// all 58 feasible problems, in <= 129 iterations. docs/design.md §4 reports the opposite for a
// formulation without the L_jj bounds, where μ has nothing to act on. Hence IpoptOptions'
// default Monotone.
const char* mu_strategy_name(IpoptOptions::MuStrategy m) {
  return m == IpoptOptions::MuStrategy::Monotone ? "monotone" : "adaptive";
}

// Ipopt treats |bound| >= 1e19 as infinite (nlp_lower_bound_inf / nlp_upper_bound_inf).
constexpr double kIpoptInf = 1e20;

// Position of the lower-triangle entry (r, c), r >= c, stored row by row.
inline int tri(int r, int c) { return r * (r + 1) / 2 + c; }

const char* status_name(Ipopt::ApplicationReturnStatus s) {
  switch (s) {
    case Ipopt::Solve_Succeeded: return "Solve_Succeeded";
    case Ipopt::Solved_To_Acceptable_Level: return "Solved_To_Acceptable_Level";
    case Ipopt::Infeasible_Problem_Detected: return "Infeasible_Problem_Detected";
    case Ipopt::Search_Direction_Becomes_Too_Small: return "Search_Direction_Becomes_Too_Small";
    case Ipopt::Diverging_Iterates: return "Diverging_Iterates";
    case Ipopt::User_Requested_Stop: return "User_Requested_Stop";
    case Ipopt::Feasible_Point_Found: return "Feasible_Point_Found";
    case Ipopt::Maximum_Iterations_Exceeded: return "Maximum_Iterations_Exceeded";
    case Ipopt::Restoration_Failed: return "Restoration_Failed";
    case Ipopt::Error_In_Step_Computation: return "Error_In_Step_Computation";
    case Ipopt::Maximum_CpuTime_Exceeded: return "Maximum_CpuTime_Exceeded";
    case Ipopt::Not_Enough_Degrees_Of_Freedom: return "Not_Enough_Degrees_Of_Freedom";
    case Ipopt::Invalid_Problem_Definition: return "Invalid_Problem_Definition";
    case Ipopt::Invalid_Option: return "Invalid_Option";
    case Ipopt::Invalid_Number_Detected: return "Invalid_Number_Detected";
    case Ipopt::Unrecoverable_Exception: return "Unrecoverable_Exception";
    case Ipopt::NonIpopt_Exception_Thrown: return "NonIpopt_Exception_Thrown";
    case Ipopt::Insufficient_Memory: return "Insufficient_Memory";
    case Ipopt::Internal_Error: return "Internal_Error";
  }
  return "Unknown_Status";
}

// Debian's MUMPS (libmumps-seq, used by Ipopt) runs OpenMP threads whose reductions change the
// rounding from run to run, and Ipopt's path follows (measured at r = 64: 85 or 86 iterations,
// and with Ipopt's default μ decrease 194 iterations in one run and the iteration limit in the
// next). One thread during the solve makes runs reproducible; the previous setting of the
// calling thread is restored. The OpenMP runtime is looked up at run time (it is loaded with
// MUMPS), so tsobs needs no OpenMP build flags; without one, nothing is changed.
class SingleThreadedOpenMp {
 public:
  SingleThreadedOpenMp() {
    // This code is a plugin loaded RTLD_LOCAL (backend.cpp): MUMPS's libgomp is then not in the
    // global scope unless the program loaded it as well, so look it up by name too.
    void* scope = RTLD_DEFAULT;
    if (!dlsym(scope, "omp_set_num_threads")) scope = gomp_ = dlopen("libgomp.so.1", RTLD_LAZY | RTLD_NOLOAD);
    if (!scope) return;
    set_ = reinterpret_cast<void (*)(int)>(dlsym(scope, "omp_set_num_threads"));
    auto get = reinterpret_cast<int (*)()>(dlsym(scope, "omp_get_max_threads"));
    if (set_ && get) {
      previous_ = get();
      set_(1);
    } else {
      set_ = nullptr;
    }
  }
  ~SingleThreadedOpenMp() {
    if (set_) set_(previous_);
    if (gomp_) dlclose(gomp_);  // the reference RTLD_NOLOAD took
  }
  SingleThreadedOpenMp(const SingleThreadedOpenMp&) = delete;
  SingleThreadedOpenMp& operator=(const SingleThreadedOpenMp&) = delete;

 private:
  void (*set_)(int) = nullptr;
  int previous_ = 1;
  void* gomp_ = nullptr;
};

class CholeskySlackNlp final : public Ipopt::TNLP {
 public:
  CholeskySlackNlp(const Problem& pb, const Vec& x0, Clock::time_point start, double time_limit_s)
      : pb_(pb), start_(start), time_limit_s_(time_limit_s) {
    nx_ = pb.num_vars();
    const int nb = static_cast<int>(pb.blocks.size());
    l_off_.resize(nb);
    g_off_.resize(nb);
    int nl = 0, m = 0;
    for (int k = 0; k < nb; ++k) {
      const int s = pb.blocks[k].size;
      l_off_[k] = nx_ + nl;
      g_off_[k] = m;
      nl += s * (s + 1) / 2;
      m += s * (s + 1) / 2;
    }
    n_ = nx_ + nl;
    m_ = m;
    build_structure();
    start_point(x0);
  }

  bool get_nlp_info(Index& n, Index& m, Index& nnz_jac_g, Index& nnz_h_lag, IndexStyleEnum& style) override {
    n = n_;
    m = m_;
    nnz_jac_g = static_cast<Index>(jrow_.size());
    nnz_h_lag = static_cast<Index>(hrow_.size());
    style = C_STYLE;
    return true;
  }

  bool get_bounds_info(Index n, Number* x_l, Number* x_u, Index m, Number* g_l, Number* g_u) override {
    for (Index j = 0; j < n; ++j) {
      x_l[j] = -kIpoptInf;
      x_u[j] = kIpoptInf;
    }
    for (int j = 0; j < nx_; ++j) {
      x_l[j] = std::max(pb_.vars[j].lower, -kIpoptInf);
      x_u[j] = std::min(pb_.vars[j].upper, kIpoptInf);
    }
    // L_k,jj >= 0: the barrier Ipopt puts on these bounds, Σ_j log L_jj = ½ log det(−M_k − εI),
    // is the log-det barrier of the SDP (Burer, Monteiro & Zhang 2002), so μ steers the iterates
    // through the interior of the LMI. With free L the only inequalities are the variable
    // bounds and μ has nothing to act on (measured on a 4-rule lipschitz max-beta problem:
    // 282 iterations, then Restoration_Failed away from the optimum; with the bounds, 93
    // iterations to CSDP's optimum).
    for (std::size_t k = 0; k < pb_.blocks.size(); ++k)
      for (int r = 0; r < pb_.blocks[k].size; ++r) x_l[l_off_[k] + tri(r, r)] = 0.0;
    for (Index i = 0; i < m; ++i) g_l[i] = g_u[i] = 0.0;
    return true;
  }

  bool get_starting_point(Index n, bool init_x, Number* x, bool init_z, Number*, Number*, Index, bool init_lambda,
                          Number*) override {
    if (init_z || init_lambda) return false;  // no warm start of multipliers is offered
    if (init_x) std::copy(z0_.begin(), z0_.begin() + n, x);
    return true;
  }

  bool eval_f(Index, const Number* x, bool, Number& f) override {
    f = 0.0;
    for (int j = 0; j < nx_; ++j) f += pb_.c(j) * x[j];
    return true;
  }

  bool eval_grad_f(Index n, const Number*, bool, Number* grad) override {
    std::fill(grad, grad + n, 0.0);
    for (int j = 0; j < nx_; ++j) grad[j] = pb_.c(j);
    return true;
  }

  bool eval_g(Index, const Number* x, bool, Index m, Number* g) override {
    std::copy(g_const_.begin(), g_const_.end(), g);
    for (const Lin& t : lin_) g[t.con] += t.v * x[t.var];
    for (const Bil& t : bil_) g[t.con] += t.v * x[t.a] * x[t.b];
    for (std::size_t k = 0; k < pb_.blocks.size(); ++k) {
      const int s = pb_.blocks[k].size;
      const Number* L = x + l_off_[k];
      Number* gk = g + g_off_[k];
      for (int r = 0; r < s; ++r)
        for (int c = 0; c <= r; ++c) {
          double acc = 0.0;
          for (int j = 0; j <= c; ++j) acc += L[tri(r, j)] * L[tri(c, j)];
          gk[tri(r, c)] += acc;
        }
    }
    (void)m;
    return true;
  }

  bool eval_jac_g(Index, const Number* x, bool, Index, Index nele, Index* iRow, Index* jCol, Number* values) override {
    if (values == nullptr) {
      std::copy(jrow_.begin(), jrow_.end(), iRow);
      std::copy(jcol_.begin(), jcol_.end(), jCol);
      return true;
    }
    std::copy(jconst_.begin(), jconst_.end(), values);
    for (const BilJ& t : bilj_) values[t.nz] += t.v * x[t.other];
    for (std::size_t k = 0; k < pb_.blocks.size(); ++k) {
      const int s = pb_.blocks[k].size;
      const Number* L = x + l_off_[k];
      for (int r = 0; r < s; ++r)
        for (int c = 0; c <= r; ++c) {
          int nz = jl_start_[g_off_[k] + tri(r, c)];
          if (r == c) {
            for (int j = 0; j <= r; ++j) values[nz++] = 2.0 * L[tri(r, j)];
          } else {
            for (int j = 0; j <= c; ++j) {
              values[nz++] = L[tri(c, j)];  // ∂/∂L_rj
              values[nz++] = L[tri(r, j)];  // ∂/∂L_cj
            }
          }
        }
    }
    (void)nele;
    return true;
  }

  bool eval_h(Index, const Number*, bool, Number, Index, const Number* lambda, bool, Index, Index* iRow, Index* jCol,
              Number* values) override {
    if (values == nullptr) {
      std::copy(hrow_.begin(), hrow_.end(), iRow);
      std::copy(hcol_.begin(), hcol_.end(), jCol);
      return true;
    }
    std::fill(values, values + hrow_.size(), 0.0);
    for (const BilH& t : bilh_) values[t.nz] += t.v * lambda[t.con];
    for (std::size_t k = 0; k < pb_.blocks.size(); ++k) {
      const int s = pb_.blocks[k].size;
      const Number* lk = lambda + g_off_[k];
      int nz = hl_start_[k];
      for (int j = 0; j < s; ++j)
        for (int c = j; c < s; ++c)
          for (int r = c; r < s; ++r) values[nz++] = (r == c ? 2.0 : 1.0) * lk[tri(r, c)];
    }
    return true;
  }

  bool intermediate_callback(Ipopt::AlgorithmMode, Index iter, Number, Number, Number, Number, Number, Number, Number,
                             Number, Index, const Ipopt::IpoptData*, Ipopt::IpoptCalculatedQuantities*) override {
    iterations_ = iter;
    // max_cpu_time counts CPU time; the wall-clock limit of SolverSettings is enforced here.
    if (std::chrono::duration<double>(Clock::now() - start_).count() > time_limit_s_) {
      stopped_for_time_ = true;
      return false;
    }
    return true;
  }

  void finalize_solution(Ipopt::SolverReturn, Index n, const Number* x, const Number*, const Number*, Index m,
                         const Number*, const Number* lambda, Number, const Ipopt::IpoptData*,
                         Ipopt::IpoptCalculatedQuantities*) override {
    x_final_ = Vec(nx_);
    for (int j = 0; j < nx_; ++j) x_final_(j) = x[j];
    z_final_.assign(x, x + n);
    lambda_final_.assign(lambda, lambda + m);
  }

  // The multiplier of block k as a symmetric matrix. Ipopt's Lagrangian is f + Σ λ g, and
  // Σ_{r>=c} λ_rc g_rc = tr(Λ (M + εI + LLᵀ)) with Λ_rr = λ_rr, Λ_rc = Λ_cr = λ_rc / 2.
  Mat multiplier(int k) const {
    const int s = pb_.blocks[k].size;
    Mat Lam(s, s);
    for (int r = 0; r < s; ++r)
      for (int c = 0; c <= r; ++c) {
        const double v = lambda_final_[g_off_[k] + tri(r, c)];
        Lam(r, c) = Lam(c, r) = r == c ? v : 0.5 * v;
      }
    return Lam;
  }
  bool have_multipliers() const { return lambda_final_.size() == static_cast<std::size_t>(m_); }
  const std::vector<double>& full_solution() const { return z_final_; }

  const Vec& solution() const { return x_final_; }
  bool stopped_for_time() const { return stopped_for_time_; }
  int iterations() const { return iterations_; }

 private:
  struct Lin { int con, var; double v; };
  struct Bil { int con, a, b; double v; };
  struct BilJ { int nz, other; double v; };
  struct BilH { int nz, con; double v; };

  void build_structure() {
    g_const_.assign(m_, 0.0);
    jl_start_.assign(m_, 0);
    std::map<std::pair<int, int>, int> hess_xx;  // (row, col) of the x–x Hessian -> nonzero
    for (std::size_t k = 0; k < pb_.blocks.size(); ++k) {
      const Block& blk = pb_.blocks[k];
      const int s = blk.size, go = g_off_[k], nt = s * (s + 1) / 2;
      for (int r = 0; r < s; ++r) g_const_[go + tri(r, r)] += pb_.epsilon;
      // The x variables each equation of this block depends on.
      std::vector<std::vector<int>> con_vars(nt);
      for (const Coef& c : blk.coefs) {
        if (c.var < 0) g_const_[go + tri(c.row, c.col)] += c.value;
        else {
          con_vars[tri(c.row, c.col)].push_back(c.var);
          lin_.push_back(Lin{go + tri(c.row, c.col), c.var, c.value});
        }
      }
      for (const BilinearCoef& b : blk.bilinear) {
        con_vars[tri(b.row, b.col)].push_back(b.var_a);
        con_vars[tri(b.row, b.col)].push_back(b.var_b);
        bil_.push_back(Bil{go + tri(b.row, b.col), b.var_a, b.var_b, b.value});
      }
      std::vector<int> x_start(nt);
      for (int r = 0; r < s; ++r)
        for (int c = 0; c <= r; ++c) {
          const int t = tri(r, c), con = go + t;
          auto& v = con_vars[t];
          std::sort(v.begin(), v.end());
          v.erase(std::unique(v.begin(), v.end()), v.end());
          x_start[t] = static_cast<int>(jrow_.size());
          for (int var : v) push_jac(con, var);
          jl_start_[con] = static_cast<int>(jrow_.size());
          const int lo = l_off_[k];
          if (r == c) {
            for (int j = 0; j <= r; ++j) push_jac(con, lo + tri(r, j));
          } else {
            for (int j = 0; j <= c; ++j) {
              push_jac(con, lo + tri(r, j));
              push_jac(con, lo + tri(c, j));
            }
          }
        }
      // Constant and bilinear parts of the x-columns of the Jacobian.
      auto nz_of = [&](int t, int var) {
        const auto& v = con_vars[t];
        return x_start[t] + static_cast<int>(std::lower_bound(v.begin(), v.end(), var) - v.begin());
      };
      jconst_.resize(jrow_.size(), 0.0);
      for (const Coef& c : blk.coefs)
        if (c.var >= 0) jconst_[nz_of(tri(c.row, c.col), c.var)] += c.value;
      for (const BilinearCoef& b : blk.bilinear) {
        const int t = tri(b.row, b.col);
        bilj_.push_back(BilJ{nz_of(t, b.var_a), b.var_b, b.value});
        bilj_.push_back(BilJ{nz_of(t, b.var_b), b.var_a, b.value});
        const std::pair<int, int> rc{std::max(b.var_a, b.var_b), std::min(b.var_a, b.var_b)};
        auto it = hess_xx.find(rc);
        if (it == hess_xx.end()) {
          it = hess_xx.emplace(rc, static_cast<int>(hrow_.size())).first;
          hrow_.push_back(rc.first);
          hcol_.push_back(rc.second);
        }
        bilh_.push_back(BilH{it->second, go + t, (b.var_a == b.var_b ? 2.0 : 1.0) * b.value});
      }
    }
    jconst_.resize(jrow_.size(), 0.0);
    // Hessian of the L parts, in the order eval_h fills it: (L_rj, L_cj), r >= c >= j.
    hl_start_.resize(pb_.blocks.size());
    for (std::size_t k = 0; k < pb_.blocks.size(); ++k) {
      const int s = pb_.blocks[k].size, lo = l_off_[k];
      hl_start_[k] = static_cast<int>(hrow_.size());
      for (int j = 0; j < s; ++j)
        for (int c = j; c < s; ++c)
          for (int r = c; r < s; ++r) {
            hrow_.push_back(lo + tri(r, j));
            hcol_.push_back(lo + tri(c, j));
          }
    }
  }

  void push_jac(int row, int col) {
    jrow_.push_back(row);
    jcol_.push_back(col);
  }

  // x0 for the problem's variables; each L_k from a Cholesky of −M_k(x0) − εI, shifted to be
  // safely positive definite: an L with a (near) zero column makes ∂g/∂L rank deficient.
  void start_point(const Vec& x0) {
    z0_.assign(n_, 0.0);
    for (int j = 0; j < nx_; ++j) z0_[j] = x0(j);
    for (std::size_t k = 0; k < pb_.blocks.size(); ++k) {
      const Block& blk = pb_.blocks[k];
      const int s = blk.size;
      Mat S = -blk.evaluate(x0) - pb_.epsilon * Mat::Identity(s, s);
      Eigen::SelfAdjointEigenSolver<Mat> es(S, Eigen::EigenvaluesOnly);
      const double lmin = es.eigenvalues().minCoeff();
      const double scale = std::max(1.0, es.eigenvalues().cwiseAbs().maxCoeff());
      const double floor = 1e-2 * scale;  // smallest eigenvalue of the shifted slack
      if (lmin < floor) S.diagonal().array() += floor - lmin;
      Eigen::LLT<Mat> llt(S);
      const Mat L = llt.matrixL();
      for (int r = 0; r < s; ++r)
        for (int c = 0; c <= r; ++c) z0_[l_off_[k] + tri(r, c)] = L(r, c);
    }
  }

  const Problem& pb_;
  Clock::time_point start_;
  double time_limit_s_;
  int nx_ = 0, n_ = 0, m_ = 0;
  std::vector<int> l_off_, g_off_;
  std::vector<double> g_const_;
  std::vector<Lin> lin_;
  std::vector<Bil> bil_;
  std::vector<Index> jrow_, jcol_;
  std::vector<double> jconst_;
  std::vector<BilJ> bilj_;
  std::vector<int> jl_start_;
  std::vector<Index> hrow_, hcol_;
  std::vector<BilH> bilh_;
  std::vector<int> hl_start_;
  std::vector<double> z0_;
  Vec x_final_;
  std::vector<double> z_final_, lambda_final_;
  bool stopped_for_time_ = false;
  int iterations_ = 0;
};

class IpoptBackend final : public Backend {
 public:
  std::string name() const override { return "ipopt"; }

  SolveResult solve(const Problem& problem, const SolverSettings& settings) override {
    problem.validate();
    settings.validate();
    const std::string mu = mu_strategy_name(settings.ipopt.mu_strategy);
    Vec x0;
    if (settings.x0.size() != 0) {
      if (settings.x0.size() != problem.num_vars())
        throw std::invalid_argument("x0 has " + std::to_string(settings.x0.size()) + " entries, the problem has " +
                                    std::to_string(problem.num_vars()) + " variables");
      x0 = settings.x0;
    } else {
      // Without a caller's start: 0 moved into the variable bounds.
      x0 = Vec::Zero(problem.num_vars());
      for (int j = 0; j < problem.num_vars(); ++j)
        x0(j) = std::clamp(0.0, problem.vars[j].lower, problem.vars[j].upper);
    }

    SolveResult res;
    res.backend = name();
    const auto start = Clock::now();
    Ipopt::ApplicationReturnStatus st = Ipopt::Internal_Error;
    Ipopt::SmartPtr<CholeskySlackNlp> nlp;
    DualCheck dual;
    int attempts = 0;
    // A KKT point of the Cholesky NLP is an optimum of the LMI problem only when every block
    // multiplier Λ_k is positive semidefinite. Where it is not, the point is a spurious
    // stationary point of the L parametrisation (some L_jj at 0: L ↦ LLᵀ is not a submersion
    // there), not of the LMI problem; a fresh Cholesky factor of the same slack removes it, so
    // Ipopt is restarted from the returned x. Measured on 60 random problems: monotone stopped
    // at such a point once, adaptive four times; each time the restart reached the optimum.
    for (attempts = 1; attempts <= kMaxAttempts; ++attempts) {
      const double elapsed = std::chrono::duration<double>(Clock::now() - start).count();
      const double remaining = settings.time_limit_s - elapsed;
      if (attempts > 1 && remaining <= 0.0) break;
      nlp = new CholeskySlackNlp(problem, x0, start, settings.time_limit_s);
      Ipopt::SmartPtr<Ipopt::IpoptApplication> app = IpoptApplicationFactory();
      app->Options()->SetStringValue("sb", "yes");  // no banner
      app->Options()->SetIntegerValue("print_level", settings.verbose ? 5 : 0);
      app->Options()->SetNumericValue("tol", settings.tolerance);
      // The equations are M + εI + LLᵀ = 0: their violation is the accuracy of every block.
      app->Options()->SetNumericValue("constr_viol_tol", settings.tolerance);
      app->Options()->SetIntegerValue("max_iter", std::max(1, settings.max_iterations - res.iterations));
      app->Options()->SetNumericValue("max_cpu_time", std::max(remaining, 1e-3));
      app->Options()->SetStringValue("mu_strategy", mu);
      if (mu == "monotone") {
        // Slower than Ipopt's defaults (0.2 and 1.5): with the defaults μ reached 1e-9 while the
        // slack factors were still far from converged, and the iterates left the optimum for
        // the restoration phase (r = 64: 194 iterations or the 3000-iteration limit, depending
        // on rounding); with these, 85 iterations.
        app->Options()->SetNumericValue("mu_linear_decrease_factor", 0.5);
        app->Options()->SetNumericValue("mu_superlinear_decrease_power", 1.2);
      }
      app->Options()->SetStringValue("hessian_approximation", "exact");
      // Reproducible: an ipopt.opt lying in the working directory must not change the solve.
      st = app->Initialize("");
      if (st == Ipopt::Solve_Succeeded) {
        const SingleThreadedOpenMp one_thread;
        st = app->OptimizeTNLP(Ipopt::SmartPtr<Ipopt::TNLP>(GetRawPtr(nlp)));
      }
      res.iterations += IsValid(app->Statistics()) ? app->Statistics()->IterationCount() : nlp->iterations();
      if (st != Ipopt::Solve_Succeeded) break;
      dual = check_dual(problem, *nlp, settings.tolerance);
      if (dual.psd) break;
      if (nlp->solution().size() != problem.num_vars() || !nlp->solution().allFinite()) break;
      x0 = nlp->solution();
    }
    attempts = std::min(attempts, kMaxAttempts);
    res.time_s = std::chrono::duration<double>(Clock::now() - start).count();
    res.raw_status = static_cast<int>(st);
    res.raw_status_name = status_name(st);
    res.stop_reason = StopReason::BackendReported;

    res.x = nlp->solution();
    const bool have_x = res.x.size() == problem.num_vars() && res.x.allFinite();
    if (have_x) {
      res.objective = problem.c.dot(res.x);
      res.worst_lambda_max = problem.worst_violation(res.x) - problem.epsilon;
    }
    // "satisfies every block": M_k ⪯ −εI up to the constraint tolerance asked of Ipopt.
    const bool feasible_point = have_x && res.worst_lambda_max + problem.epsilon <= settings.tolerance;
    switch (st) {
      case Ipopt::Solve_Succeeded:
        res.status = dual.psd ? SolveStatus::Optimal : feasible_point ? SolveStatus::Feasible : SolveStatus::NumericalError;
        break;
      case Ipopt::Solved_To_Acceptable_Level:
      case Ipopt::Feasible_Point_Found:
      case Ipopt::Search_Direction_Becomes_Too_Small:
      case Ipopt::Restoration_Failed:
        res.status = feasible_point ? SolveStatus::Feasible : SolveStatus::NumericalError;
        break;
      case Ipopt::Infeasible_Problem_Detected: res.status = SolveStatus::Infeasible; break;
      case Ipopt::Diverging_Iterates: res.status = SolveStatus::Unbounded; break;
      case Ipopt::Maximum_Iterations_Exceeded: res.status = SolveStatus::IterationLimit; break;
      case Ipopt::Maximum_CpuTime_Exceeded: res.status = SolveStatus::TimeLimit; break;
      case Ipopt::User_Requested_Stop:  // only the wall-clock check stops Ipopt
        res.status = nlp->stopped_for_time() ? SolveStatus::TimeLimit : SolveStatus::NumericalError;
        break;
      default: res.status = SolveStatus::NumericalError; break;
    }
    if (st == Ipopt::Solve_Succeeded && res.status != SolveStatus::Optimal && res.time_s >= settings.time_limit_s)
      res.status = SolveStatus::TimeLimit;
    char buf[160];
    res.message = "Ipopt " + res.raw_status_name + " after " + std::to_string(res.iterations) + " iterations";
    if (attempts > 1) res.message += " (" + std::to_string(attempts) + " starts)";
    if (st == Ipopt::Solve_Succeeded) {
      std::snprintf(buf, sizeof buf, ", block multipliers min eig %.3g (|max| %.3g)%s", dual.min_eig, dual.max_abs,
                    dual.psd ? "" : ": not PSD, a stationary point of the NLP, not an LMI optimum");
      res.message += buf;
    }
    if (have_x) {
      std::snprintf(buf, sizeof buf, ", worst lambda_max %.3g (epsilon %.3g)", res.worst_lambda_max, problem.epsilon);
      res.message += buf;
    }
    return res;
  }

 private:
  struct DualCheck {
    bool psd = false;
    double min_eig = std::numeric_limits<double>::quiet_NaN();
    double max_abs = 0.0;
  };

  // Λ_k ⪰ 0 for every block, up to 100·tolerance relative to the largest multiplier: at the
  // optimum Ipopt's Λ_k ≈ μ S_k⁻¹ is positive definite with eigenvalues >= ~1e-12 (measured),
  // while the spurious points measured had min eig between −4e-3 and −0.3 of the largest.
  static DualCheck check_dual(const Problem& problem, const CholeskySlackNlp& nlp, double tolerance) {
    DualCheck d;
    if (!nlp.have_multipliers()) return d;
    d.min_eig = kInf;
    for (std::size_t k = 0; k < problem.blocks.size(); ++k) {
      Eigen::SelfAdjointEigenSolver<Mat> es(nlp.multiplier(static_cast<int>(k)), Eigen::EigenvaluesOnly);
      if (es.info() != Eigen::Success) return d;
      d.min_eig = std::min(d.min_eig, es.eigenvalues().minCoeff());
      d.max_abs = std::max(d.max_abs, es.eigenvalues().cwiseAbs().maxCoeff());
    }
    d.psd = d.min_eig >= -1e2 * tolerance * std::max(1.0, d.max_abs);
    return d;
  }
};

}  // namespace

}  // namespace tsobs::synth

// The plugin's two entry points (plugin_abi.hpp); everything else in it is hidden.
extern "C" TSOBS_PLUGIN_EXPORT const char* tsobs_plugin_build_id() { return TSOBS_BUILD_ID; }
extern "C" TSOBS_PLUGIN_EXPORT tsobs::synth::Backend* tsobs_make_ipopt_backend() {
  return new tsobs::synth::IpoptBackend();
}
