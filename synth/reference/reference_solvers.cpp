// The reference-solver runner (reference_solvers.hpp).

#include "reference_solvers.hpp"

#include "tsobs/model/format.hpp"

#include <sys/wait.h>

#include <array>
#include <chrono>
#include <cmath>
#include <cstdio>
#include <cstdlib>
#include <filesystem>
#include <fstream>
#include <regex>
#include <sstream>
#include <stdexcept>
#include <vector>

namespace tsobs::synth {

namespace {

// Single-quoted for /bin/sh.
std::string sh_quote(const std::string& s) {
  std::string q = "'";
  for (char ch : s) {
    if (ch == '\'') q += "'\\''";
    else q += ch;
  }
  return q + "'";
}

std::string read_file(const std::filesystem::path& p) {
  std::ifstream in(p);
  if (!in) return {};
  std::ostringstream os;
  os << in.rdbuf();
  return os.str();
}

// SDPA data may separate numbers with ",", "{", "}", "(", ")" as well as blanks.
std::string normalise_separators(std::string s) {
  for (char& ch : s)
    if (ch == ',' || ch == '{' || ch == '}' || ch == '(' || ch == ')') ch = ' ';
  return s;
}

// The objective vector c of a .dat-s file (to recompute cᵀx at full precision).
Vec read_objective(const std::string& path) {
  std::ifstream in(path);
  std::string line, body;
  while (std::getline(in, line)) {
    if (!line.empty() && (line[0] == '"' || line[0] == '*')) continue;  // comments
    body += normalise_separators(line) + "\n";
  }
  std::istringstream is(body);
  int m = 0, nb = 0;
  if (!(is >> m >> nb) || m <= 0 || nb <= 0) return {};
  for (int b = 0; b < nb; ++b) {
    int s;
    if (!(is >> s)) return {};
  }
  Vec c(m);
  for (int j = 0; j < m; ++j)
    if (!(is >> c(j))) return {};
  return c;
}

// The first line of a CSDP / DSDP solution file: the vector y (= our x).
Vec read_first_vector(const std::filesystem::path& p, int m) {
  std::ifstream in(p);
  std::string line;
  if (m <= 0 || !std::getline(in, line)) return {};
  std::istringstream is(normalise_separators(line));
  Vec y(m);
  for (int j = 0; j < m; ++j)
    if (!(is >> y(j))) return {};
  return y;
}

double find_number(const std::string& text, const std::string& pattern) {
  std::smatch mt;
  if (std::regex_search(text, mt, std::regex(pattern + R"(\s*([-+]?[0-9.]+(?:[eE][-+]?[0-9]+)?))")))
    return std::strtod(mt[1].str().c_str(), nullptr);
  return std::numeric_limits<double>::quiet_NaN();
}

/// Last match of `re` (group 1) in text as an integer, −1 if none.
int last_count(const std::string& text, const std::regex& re) {
  int v = -1;
  for (auto it = std::sregex_iterator(text.begin(), text.end(), re); it != std::sregex_iterator(); ++it)
    v = std::stoi((*it)[1].str());
  return v;
}

std::string tail_lines(const std::string& s, int lines) {
  std::size_t pos = s.size();
  for (int i = 0; i <= lines && pos > 0; ++i) {
    pos = s.rfind('\n', pos - 1);
    if (pos == std::string::npos) return s;
  }
  return s.substr(pos + 1);
}

// SDPA's parameters: its defaults except
//  - epsilonStar (relative gap) 1e-6 instead of 1e-7: on these problems SDPA stalls near a gap
//    of 5e-7 ("Strange behavior : primal < dual") and reports pdFEAS at the default; 1e-6 is
//    still ten times finer than the 1e-5 agreement the tests and the benchmark ask;
//  - lambdaStar (initial X = Y = λ*I) 1e4 instead of 1e2: SDPA wants λ* above the size of the
//    solution, and with the default bounds κ_P = κ_W = 1e4 the default stops at iteration 0
//    (noINFO); small problems cost a few more iterations;
//  - lowerBound / upperBound ±1e10 instead of ±1e5: SDPA declares a problem unbounded once its
//    objective passes them, and ours legitimately reach |cᵀx| ~ 1e5 (t ≈ −2κ_P with κ_P = 1e4);
//  - xVec printed with 17 digits (the default %+8.3e keeps 4), X and Y not printed at all.
constexpr const char* kSdpaParams =
    "200\tunsigned int maxIteration;\n"
    "1.0E-6\tdouble 0.0 < epsilonStar;\n"
    "1.0E4\tdouble 0.0 < lambdaStar;\n"
    "2.0\tdouble 1.0 < omegaStar;\n"
    "-1.0E10\tdouble lowerBound;\n"
    "1.0E10\tdouble upperBound;\n"
    "0.1\tdouble 0.0 <= betaStar <  1.0;\n"
    "0.2\tdouble 0.0 <= betaBar  <  1.0, betaStar <= betaBar;\n"
    "0.9\tdouble 0.0 < gammaStar  <  1.0;\n"
    "1.0E-7\tdouble 0.0 < epsilonDash;\n"
    "%+.16e\tchar*  xPrint\n"
    "NOPRINT\tchar*  XPrint\n"
    "NOPRINT\tchar*  YPrint\n"
    "%+10.16e\tchar*  infPrint\n";

}  // namespace

ReferenceResult run_reference_solver(const std::string& solver, const std::string& dat_s_path, double time_limit_s) {
  namespace fs = std::filesystem;
  if (solver != "sdpa" && solver != "csdp" && solver != "dsdp")
    throw std::invalid_argument("unknown reference solver '" + solver + "' (expected sdpa, csdp or dsdp)");
  if (!(time_limit_s > 0.0) || !std::isfinite(time_limit_s))
    throw std::invalid_argument("reference solver time limit must be a finite number > 0");
  std::error_code ec;
  if (!fs::is_regular_file(dat_s_path, ec))
    throw std::invalid_argument("SDPA file '" + dat_s_path + "' does not exist or is not a file");

  ReferenceResult res;
  res.solver = solver;
  const fs::path file = fs::absolute(dat_s_path);
  std::string tmpl = (fs::temp_directory_path() / "tsobs-ref-XXXXXX").string();
  if (mkdtemp(tmpl.data()) == nullptr) {
    res.status = "failed";
    res.message = "cannot create a temporary directory";
    return res;
  }
  const fs::path dir = tmpl;
  const std::string binary = solver == "dsdp" ? "dsdp5" : solver;
  // -k 5: SIGKILL 5 s after the SIGTERM, for a solver that ignores it.
  const std::string timeout = "timeout -k 5 " + fmt(time_limit_s, kRoundTripDigits) + " ";
  std::string run;
  if (solver == "sdpa") {
    std::ofstream(dir / "param.sdpa") << kSdpaParams;
    run = timeout + "sdpa -ds " + sh_quote(file.string()) + " -o out.txt -p param.sdpa -numThreads 1";
  }
  else if (solver == "csdp")
    run = timeout + "csdp " + sh_quote(file.string()) + " sol.txt";
  else
    run = "ulimit -s unlimited 2>/dev/null; " + timeout + "dsdp5 " + sh_quote(file.string()) + " -save sol.txt";
  res.command = "cd " + sh_quote(dir.string()) + " && { command -v " + binary +
                " >/dev/null 2>&1 || exit 127; export OMP_NUM_THREADS=1 OPENBLAS_NUM_THREADS=1; " + run + " 2>&1; }";
  const std::string& shell = res.command;

  const auto start = std::chrono::steady_clock::now();
  std::string output;
  int wstatus = -1;
  if (FILE* pipe = popen(shell.c_str(), "r")) {
    std::array<char, 4096> buf;
    std::size_t got;
    while ((got = std::fread(buf.data(), 1, buf.size(), pipe)) > 0) output.append(buf.data(), got);
    wstatus = pclose(pipe);
  }
  res.wall_time_s = std::chrono::duration<double>(std::chrono::steady_clock::now() - start).count();
  res.exit_code = wstatus >= 0 && WIFEXITED(wstatus) ? WEXITSTATUS(wstatus) : -1;
  const std::string out_file = solver == "sdpa" ? read_file(dir / "out.txt") : std::string();
  const Vec c = read_objective(file.string());
  res.output_tail = tail_lines(output + out_file, 25);

  if (res.exit_code == 127) {
    res.status = "failed";
    res.message = binary + " not found on PATH";
  } else if (res.exit_code == 124 || res.exit_code == 137) {
    res.status = "time_limit";
    res.message = solver + " killed after the time limit of " + fmt(time_limit_s, kRoundTripDigits) + " s";
  } else if (res.exit_code < 0 || res.exit_code >= 128) {
    res.status = "failed";
    res.message = solver + " crashed or was killed (exit code " + std::to_string(res.exit_code) + ")";
  } else if (solver == "sdpa") {
    std::smatch mt;
    if (std::regex_search(out_file, mt, std::regex(R"(phase\.value\s*=\s*(\w+))"))) res.raw_status = mt[1];
    res.printed_primal = find_number(out_file, R"(objValPrimal\s*=)");
    res.printed_dual = find_number(out_file, R"(objValDual\s*=)");
    res.objective = res.printed_primal;  // SDPA's primal is our problem
    if (std::regex_search(out_file, mt, std::regex(R"(xVec\s*=\s*\{([^}]*)\})"))) {
      std::istringstream is(normalise_separators(mt[1]));
      std::vector<double> v;
      double t;
      while (is >> t) v.push_back(t);
      res.x = Eigen::Map<Vec>(v.data(), static_cast<Eigen::Index>(v.size()));
    }
    const std::string& ph = res.raw_status;
    if (ph == "pdOPT") res.status = "optimal";
    else if (ph == "pUNBD" || ph == "pFEAS_dINF") res.status = "unbounded";
    else if (ph == "dUNBD" || ph == "pINF_dFEAS" || ph == "pdINF") res.status = "infeasible";
    else if (ph.empty()) res.status = "failed";
    else res.status = "not_optimal";
    res.message = "SDPA phase " + (ph.empty() ? std::string("unknown (no output file)") : ph);
  } else if (solver == "csdp") {
    std::smatch mt;
    std::string line;
    if (std::regex_search(output, mt, std::regex(R"(((?:Partial )?Success|Failure)[^\n]*)"))) line = mt[0];
    res.raw_status = "exit " + std::to_string(res.exit_code) + (line.empty() ? "" : ": " + line);
    res.printed_primal = find_number(output, R"(Primal objective value:)");
    res.printed_dual = find_number(output, R"(Dual objective value:)");
    res.objective = res.printed_dual;  // CSDP's dual (min aᵀy) is our problem
    // CSDP exit codes: 0 solved, 1 its primal infeasible (our problem unbounded), 2 its dual
    // infeasible (ours infeasible), 3 partial success, 4 iteration limit, 5-10 failures.
    switch (res.exit_code) {
      case 0: res.status = "optimal"; break;
      case 1: res.status = "unbounded"; break;
      case 2: res.status = "infeasible"; break;
      case -1: res.status = "failed"; break;
      default: res.status = res.exit_code <= 10 ? "not_optimal" : "failed"; break;
    }
    if (res.status == "optimal") res.x = read_first_vector(dir / "sol.txt", static_cast<int>(c.size()));
    res.message = "CSDP " + res.raw_status;
  } else {
    const bool converged = output.find("DSDP Converged") != std::string::npos;
    const bool our_infeasible = output.find("DSDP Primal Unbounded, Dual Infeasible") != std::string::npos;
    const bool our_unbounded = output.find("DSDP Dual Unbounded, Primal Infeasible") != std::string::npos;
    std::smatch mt;
    if (std::regex_search(output, mt, std::regex(R"(DSDP (Converged|Terminated|Finished|Dual Unbounded|Primal Unbounded)[^\n]*)")))
      res.raw_status = mt[0];
    if (our_infeasible) res.raw_status += "; DSDP Primal Unbounded, Dual Infeasible";
    if (our_unbounded) res.raw_status += "; DSDP Dual Unbounded, Primal Infeasible";
    res.printed_primal = find_number(output, R"(P Objective\s*:)");
    res.printed_dual = find_number(output, R"(DSDP Solution:)");
    res.objective = -res.printed_dual;  // DSDP maximises −cᵀx
    // DSDP says "Converged" also when it stopped at its bound on y with its primal infeasible
    // (measured on min x s.t. x <= 0: "P Infeasible: 5.00e-01"), so its own infeasibility
    // measures must be small as well; 1e-6 against the 1e-12 it prints at true optima.
    const double p_inf = find_number(output, R"(P Infeasible:)");
    const double d_inf = find_number(output, R"(D Infeasible:)");
    const bool small_infeas = !(p_inf > 1e-6) && !(d_inf > 1e-6);  // NaN (not printed) passes
    if (our_infeasible) res.status = "infeasible";
    else if (our_unbounded) res.status = "unbounded";
    else if (converged && !small_infeas) {
      res.status = "not_optimal";
      res.raw_status += "; P Infeasible " + fmt(p_inf, kRoundTripDigits) + ", D Infeasible " + fmt(d_inf, kRoundTripDigits);
    } else if (converged) res.status = "optimal";
    else if (res.raw_status.empty()) res.status = "failed";
    else res.status = "not_optimal";
    if (res.status == "optimal") res.x = read_first_vector(dir / "sol.txt", static_cast<int>(c.size()));
    res.message = "DSDP " + (res.raw_status.empty() ? std::string("gave no status line") : res.raw_status);
    if (res.exit_code != 0 && res.status != "optimal") res.message += " (exit code " + std::to_string(res.exit_code) + ")";
  }
  // From the whole output, not its tail (at most 9 digits: stoi cannot overflow). SDPA's count
  // is in out.txt ("Iteration =", not the "maxIteration =" of its parameter echo) above the
  // solution vector, whose megabytes at large r are not searched again.
  if (solver == "sdpa")
    res.iterations = last_count(out_file.substr(0, out_file.find("xVec")), std::regex(R"(\bIteration\s*=\s*(\d{1,9}))"));
  else if (solver == "csdp") res.iterations = last_count(output, std::regex(R"(Iter:\s*(\d{1,9}))"));
  else  // DSDP's log prints every 10th iteration and the last: "<k>   <PP obj>   <DD obj> …"
    res.iterations = last_count(output, std::regex(R"((?:^|\n)(\d{1,9})\s+[-+]?\d\.\d+e[-+]\d+\s+[-+]?\d\.\d+e[-+]\d+)"));
  if (res.x.size() != 0 && (res.x.size() != c.size() || !res.x.allFinite())) res.x.resize(0);
  // cᵀx at full precision from CSDP's / DSDP's solution vector (SDPA prints objValPrimal with
  // 17 digits already).
  if (solver != "sdpa" && res.x.size() > 0) res.objective = c.dot(res.x);
  fs::remove_all(dir, ec);
  return res;
}

}  // namespace tsobs::synth
