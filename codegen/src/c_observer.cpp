// The discrete observer as plain C99 (docs/design.md §12); see c_observer.hpp. Every function
// written here is the C twin of a C++ function of verify/ (observer.cpp: Observer::rhs,
// discrete_observer.cpp: DiscreteObserver::step) or model/ (TSModel::memberships, ts_rhs):
// the same loops, the same association of every sum, the same literals.
#include "tsobs/codegen/c_observer.hpp"
#include "tsobs/model/condition.hpp"
#include "tsobs/model/format.hpp"
#include "tsobs/model/model_file.hpp"
#include "tsobs/verify/observer.hpp"

#include <cctype>
#include <set>
#include <sstream>
#include <stdexcept>

namespace tsobs::codegen {

namespace {

const std::set<std::string>& c_keywords() {
  static const std::set<std::string> k = {
      "auto",     "break",   "case",     "char",   "const",    "continue", "default",  "do",      "double",
      "else",     "enum",    "extern",   "float",  "for",      "goto",     "if",       "inline",  "int",
      "long",     "register", "restrict", "return", "short",   "signed",   "sizeof",   "static",  "struct",
      "switch",   "typedef", "union",    "unsigned", "void",   "volatile", "while",    "_Bool",   "_Complex",
      "_Imaginary"};
  return k;
}

/// Text safe inside a C block comment: no "*/", no control characters.
std::string comment_safe(const std::string& s) {
  std::string out;
  for (std::size_t i = 0; i < s.size(); ++i) {
    const unsigned char c = static_cast<unsigned char>(s[i]);
    if (s[i] == '*' && i + 1 < s.size() && s[i + 1] == '/') {
      out += "* ";
      continue;
    }
    out += (c < 0x20 || c == 0x7f) ? ' ' : s[i];
  }
  return out;
}

/// A comment paragraph " * label text…", wrapped at 100 columns.
std::string comment_item(const std::string& label, const std::string& text) {
  std::istringstream words(comment_safe(text));
  std::string out, line = " * " + label, word;
  const std::string indent(3 + label.size(), ' ');
  bool first = true;
  while (words >> word) {
    if (!first && line.size() + 1 + word.size() > 100) {
      out += line + "\n";
      line = " *" + indent.substr(2);
      first = true;
    }
    line += (first ? "" : " ") + word;
    first = false;
  }
  return out + line + "\n";
}

/// {a, b, …} of a matrix row by row, nested as a C initialiser of [rows][cols].
std::string matrix_init(const CCode& code, const Mat& M, const std::string& indent) {
  std::string s = "{";
  for (Eigen::Index i = 0; i < M.rows(); ++i) {
    s += (i ? ",\n" + indent + " {" : "{");
    for (Eigen::Index j = 0; j < M.cols(); ++j) s += (j ? ", " : "") + code.literal(M(i, j));
    s += "}";
  }
  return s + "}";
}

std::string matrices_init(const CCode& code, const std::vector<Mat>& Ms) {
  std::string s = "{\n";
  for (std::size_t i = 0; i < Ms.size(); ++i) s += "  " + matrix_init(code, Ms[i], "  ") + (i + 1 < Ms.size() ? ",\n" : "\n");
  return s + "}";
}

}  // namespace

bool is_c_identifier(const std::string& s) {
  if (s.empty() || !(std::isalpha(static_cast<unsigned char>(s[0])) || s[0] == '_')) return false;
  for (char c : s)
    if (!(std::isalnum(static_cast<unsigned char>(c)) || c == '_') || static_cast<unsigned char>(c) > 0x7f) return false;
  if (s.size() >= 2 && s[0] == '_' && (s[1] == '_' || std::isupper(static_cast<unsigned char>(s[1])))) return false;
  return !c_keywords().count(s);
}

std::string c_identifier_from(const std::string& name) {
  std::string s;
  for (char c : name) {
    const bool ok = static_cast<unsigned char>(c) < 0x80 && (std::isalnum(static_cast<unsigned char>(c)) || c == '_');
    if (ok) s += c;
    else if (!s.empty() && s.back() != '_') s += '_';
  }
  while (!s.empty() && s.back() == '_') s.pop_back();
  while (!s.empty() && s.front() == '_') s.erase(s.begin());
  if (s.empty()) s = "observer";
  if (std::isdigit(static_cast<unsigned char>(s[0]))) s = "m_" + s;
  if (c_keywords().count(s)) s += "_observer";
  return s;
}

void CObserverSettings::validate() const {
  if (!is_c_identifier(name))
    throw std::invalid_argument("--name: '" + name +
                                "' is not a C identifier (letters, digits and '_', not starting with a digit, not a "
                                "keyword, not starting with '__' or '_' and a capital)");
  verify::validate_sample_time(sample_time, "--sample-time");
}

CObserver generate_c_observer(const TSModel& model, const GainsFile& gains, const CObserverProof& proof,
                              const CObserverSettings& settings) {
  settings.validate();
  const verify::Observer observer(model, gains);  // the checks of the C++ observer, and its form
  const CCode code{settings.single};
  const std::string N = settings.name, R = code.real();
  auto L = [&](double v) { return code.literal(v); };
  const int n = model.n(), m = model.m(), p = model.p(), r = model.rules();
  const int P = static_cast<int>(model.premises.size());
  const bool common = observer.form() == verify::ObserverForm::CommonGainNonlinear;
  // What needs the plant's C: the premises of a multi-rule fuzzy observer, f (or the T-S
  // model's premises) for the common-gain observer.
  std::optional<PlantCSource> plant_c;
  if (model.plant) plant_c = model.plant->c_source(code);
  else if (P > 0) plant_c = make_ts_plant(model)->c_source(code);  // linear premises, as Observer evaluates them
  const bool needs_premises = r > 1;
  const bool needs_f = common && model.plant;
  if ((needs_premises || needs_f) && !plant_c)
    throw std::invalid_argument("MODEL: the plant of '" + model.name +
                                "' cannot be written as C (it has no C source for its premise values" +
                                std::string(needs_f ? " and f(x, u)" : "") +
                                "); export-c supports the built-in FJRM, plant files and premises linear in the state");
  const bool ts_f = common && (!model.plant || !plant_c->f);  // f is the T-S model itself

  const double T = settings.sample_time;
  const std::string upper = [&] {
    std::string s;
    for (char c : N) s += static_cast<char>(std::toupper(static_cast<unsigned char>(c)));
    return s;
  }();

  // --- header -------------------------------------------------------------------------------
  const verify::Certificate& cont = proof.continuous;
  const verify::SamplePeriodCertificate& sp = proof.sample_period;
  const verify::MaxSampleTime& mx = proof.max_sample_time;
  const ConditionInfo& info = condition_info(parse_condition(gains.condition));
  std::string h = "/* " + N + ".h - discrete-time observer generated by tsobs " TSOBS_VERSION " (tsobs export-c).\n *\n";
  h += comment_item("Model:        ", model.name + ", fingerprint " + model_fingerprint(model) + "; " + std::to_string(n) +
                                         " states, " + std::to_string(m) + " inputs, " + std::to_string(p) + " outputs, " +
                                         std::to_string(r) + " rules");
  const std::string premise_note = info.id != Condition::Nominal ? std::string()
                                   : model.premises_measured()      ? std::string("; premises measured")
                                                                    : std::string("; premises not measured");
  h += comment_item("Condition:    ", gains.condition + " (" + info.inequality + premise_note + "), objective " + gains.objective +
                                         ", alpha = " + fmt(gains.alpha, 6) +
                                         (info.has_beta ? ", beta* = " + fmt(gains.beta, 6) : std::string()));
  h += comment_item("Verdict:      ", std::string(verify::to_string(cont.verdict)) + " (tsobs verify, continuous time): margin " +
                                         fmt(cont.margin, 4) + " against a rounding bound of " + fmt(cont.proof_bound, 3));
  h += comment_item("Guarantee:    ", (cont.verdict == verify::Verdict::Verified ? cont.headline() : std::string("NOT proved")) +
                                         " - " + cont.guarantee);
  h += comment_item("Sample time:  ", fmt(T, kRoundTripDigits) + " s, method " + verify::to_string(settings.method) +
                                         " (u and y measured at the start of each period and held over it: zero-order hold)");
  h += comment_item("Sample-period certificate: ", std::string(verify::to_string(sp.verdict)) + " - " + sp.message);
  h += comment_item("  covers:     ", sp.guarantee);
  for (const std::string& a : sp.assumptions) h += comment_item("  assuming (not proved by tsobs): ", a);
  h += comment_item("  between samples: ", sp.defect_note);
  h += comment_item("  max_sample_time (" + std::string(verify::to_string(settings.method)) + "): ",
                    (mx.verdict == verify::Verdict::Verified ? fmt(mx.max_sample_time, 6) + " s" : std::string("n/a")) +
                        " - " + mx.message);
  h += comment_item("Arithmetic:   ", R + "; " +
                                         (settings.single
                                              ? std::string("an approximation of tsobs' double-precision observer (the "
                                                            "certificates are about the exact map; float rounding adds "
                                                            "to the defect d_k)")
                                              : std::string("the operations of `tsobs estimate` in the same order: the same "
                                                            "bits when compiled without floating-point contraction "
                                                            "(-std=c99, or -ffp-contract=off)")));
  h += " */\n";
  const std::string guard = "TSOBS_" + upper + "_H";
  h += "#ifndef " + guard + "\n#define " + guard + "\n\n#ifdef __cplusplus\nextern \"C\" {\n#endif\n\n";
  h += "#define " + N + "_NX " + std::to_string(n) + "\n";
  h += "#define " + N + "_NU " + std::to_string(m) + "\n";
  h += "#define " + N + "_NY " + std::to_string(p) + "\n";
  h += "#define " + N + "_SAMPLE_TIME " + L(T) + " /* s */\n\n";
  h += "typedef struct { " + R + " xhat[" + N + "_NX]; } " + N + "_state;\n\n";
  h += "/* the estimate x^ := xhat0 */\n";
  h += "void " + N + "_init(" + N + "_state *s, const " + R + " xhat0[" + N + "_NX]);\n";
  h += "/* advance the estimate by one sample period, u and y measured at the start of it (ZOH)";
  h += m == 0 ? "; the model has no input: u is not read and may be NULL */\n" : " */\n";
  h += "void " + N + "_step(" + N + "_state *s, const " + R + (m == 0 ? " *u" : " u[" + N + "_NU]") + ", const " + R + " y[" +
       N + "_NY]);\n\n";
  h += "#ifdef __cplusplus\n}\n#endif\n\n#endif /* " + guard + " */\n";

  // --- source: data ---------------------------------------------------------------------------
  std::string c = "/* " + N + ".c - generated by tsobs " TSOBS_VERSION " (tsobs export-c); see " + N + ".h. */\n";
  c += "#include \"" + N + ".h\"\n\n#include <math.h>\n\n";
  c += "/* The model and the gains as exact literals (row-major). */\n";
  c += "static const " + R + " " + N + "_C[" + std::to_string(p) + "][" + std::to_string(n) + "] = " +
       matrix_init(code, model.C, "") + ";\n";
  const bool rules_needed = !common || ts_f;
  if (rules_needed) {
    c += "static const " + R + " " + N + "_A[" + std::to_string(r) + "][" + std::to_string(n) + "][" + std::to_string(n) +
         "] = " + matrices_init(code, model.A) + ";\n";
    if (m > 0)
      c += "static const " + R + " " + N + "_B[" + std::to_string(r) + "][" + std::to_string(n) + "][" + std::to_string(m) +
           "] = " + matrices_init(code, model.B) + ";\n";
  }
  std::vector<Mat> G;
  for (int i = 0; i < (common || gains.common_gain ? 1 : r); ++i) G.push_back(observer.gain(i));
  c += "static const " + R + " " + N + "_G[" + std::to_string(G.size()) + "][" + std::to_string(n) + "][" +
       std::to_string(p) + "] = " + matrices_init(code, G) + ";\n";
  const std::string Gi = (common || gains.common_gain) ? N + "_G[0]" : N + "_G[i]";
  if (observer.premises_from_output())
    c += "static const " + R + " " + N + "_Cpinv[" + std::to_string(n) + "][" + std::to_string(p) + "] = " +
         matrix_init(code, observer.output_pinv(), "") + "; /* C+: premises at x^ + C+(y - C x^) */\n";
  const bool memberships = (rules_needed && r > 1);
  if (memberships) {
    std::string lo, width;
    for (int j = 0; j < P; ++j) {
      lo += (j ? ", " : "") + L(model.premises[static_cast<std::size_t>(j)].min);
      width += (j ? ", " : "") + L(model.premises[static_cast<std::size_t>(j)].max - model.premises[static_cast<std::size_t>(j)].min);
    }
    c += "static const " + R + " " + N + "_premise_min[" + std::to_string(P) + "] = {" + lo + "};\n";
    c += "static const " + R + " " + N + "_premise_width[" + std::to_string(P) + "] = {" + width + "};\n";
  }
  c += "\n";

  // --- source: functions -----------------------------------------------------------------------
  if (memberships) {
    c += "/* The premise values q(x) (the plant's own code). */\n";
    c += "static void " + N + "_premises(const " + R + " *x, " + R + " *q) {\n" + plant_c->premises + "}\n\n";
    c += "/* Memberships h_i = prod_j L(b_ij, q_j), q clipped to [min, max] (TSModel::memberships): premise j\n"
         " * appended as the next less significant bit, index k -> 2k (Small), 2k + 1 (Big). */\n";
    c += "static void " + N + "_memberships(const " + R + " *q, " + R + " *h) {\n";
    c += "  int size = 1, j, k;\n  h[0] = " + L(1.0) + ";\n";
    c += "  for (j = 0; j < " + std::to_string(P) + "; ++j) {\n";
    c += "    " + R + " t = (q[j] - " + N + "_premise_min[j]) / " + N + "_premise_width[j];\n";
    c += "    " + R + " big, small;\n";
    c += "    if (t < " + L(0.0) + ") t = " + L(0.0) + ";\n    else if (t > " + L(1.0) + ") t = " + L(1.0) + ";\n";
    c += "    big = t;\n    small = " + L(1.0) + " - t;\n";
    c += "    for (k = size - 1; k >= 0; --k) { /* from the top: h[k] is read before 2k, 2k + 1 overwrite it */\n";
    c += "      h[2 * k + 1] = h[k] * big;\n      h[2 * k] = h[k] * small;\n    }\n    size *= 2;\n  }\n}\n\n";
  }
  // Σ_i h_i (A_i x + B_i u [+ G_i ν]) with the sums of TSModel::ts_rhs / Observer::rhs.
  auto rule_sum = [&](const std::string& x, const std::string& out, bool with_gain) {
    std::string s = "  for (i = 0; i < " + std::to_string(r) + "; ++i) {\n";
    s += "    if (h[i] == " + L(0.0) + ") continue;\n";
    s += "    for (a = 0; a < " + std::to_string(n) + "; ++a) {\n      " + R + " v = " + L(0.0) + ";\n";
    s += "      for (l = 0; l < " + std::to_string(n) + "; ++l) v += " + N + "_A[i][a][l] * " + x + "[l];\n";
    if (m > 0) s += "      for (l = 0; l < " + std::to_string(m) + "; ++l) v += " + N + "_B[i][a][l] * u[l];\n";
    if (with_gain) s += "      for (l = 0; l < " + std::to_string(p) + "; ++l) v += " + Gi + "[a][l] * nu[l];\n";
    s += "      " + out + "[a] += h[i] * v;\n    }\n  }\n";
    return s;
  };
  const std::string hdecl = "  " + R + " h[" + std::to_string(r) + "];\n";
  const std::string qdecl = P > 0 ? "  " + R + " q[" + std::to_string(P) + "];\n" : "";
  const std::string uparam = "const " + R + " *u";
  if (common) {
    c += "/* The plant's f(x, u)" + std::string(ts_f ? ": the T-S model itself (TSModel::ts_rhs)" : " (its own code)") + ". */\n";
    c += "static void " + N + "_f(const " + R + " *x, " + uparam + ", " + R + " *dx) {\n";
    if (ts_f) {
      c += "  int i, a, l;\n" + hdecl + qdecl;
      c += "  for (a = 0; a < " + std::to_string(n) + "; ++a) dx[a] = " + L(0.0) + ";\n";
      if (r > 1) c += "  " + N + "_premises(x, q);\n  " + N + "_memberships(q, h);\n";
      else c += "  h[0] = " + L(1.0) + ";\n";
      c += rule_sum("x", "dx", false);
      if (m == 0) c += "  (void)u;\n";
    } else {
      c += *plant_c->f;
      if (m == 0) c += "  (void)u;\n";
    }
    c += "}\n\n";
  }
  // The observer's right-hand side F(x^, u, y) (Observer::rhs).
  c += "/* The observer's right-hand side F(x^, u, y) (" +
       std::string(common ? "x^' = f(x^, u) + G(y - C x^)" : "x^' = sum_i h_i(z^) (A_i x^ + B_i u + G_i (y - C x^))") + "). */\n";
  c += "static void " + N + "_rhs(const " + R + " *xhat, " + uparam + ", const " + R + " *y, " + R + " *d) {\n";
  c += "  int a, j, l;\n  " + R + " nu[" + std::to_string(p) + "];\n";
  if (!common) c += "  int i;\n" + hdecl + qdecl;
  if (common) c += "  " + R + " fx[" + std::to_string(n) + "];\n";
  if (observer.premises_from_output()) c += "  " + R + " point[" + std::to_string(n) + "];\n";
  c += "  for (j = 0; j < " + std::to_string(p) + "; ++j) {\n    " + R + " s = " + L(0.0) + ";\n";
  c += "    for (l = 0; l < " + std::to_string(n) + "; ++l) s += " + N + "_C[j][l] * xhat[l];\n";
  c += "    nu[j] = y[j] - s;\n  }\n";
  if (common) {
    c += "  " + N + "_f(xhat, u, fx);\n";
    c += "  for (a = 0; a < " + std::to_string(n) + "; ++a) {\n    " + R + " s = " + L(0.0) + ";\n";
    c += "    for (j = 0; j < " + std::to_string(p) + "; ++j) s += " + N + "_G[0][a][j] * nu[j];\n";
    c += "    d[a] = fx[a] + s;\n  }\n";
  } else {
    c += "  for (a = 0; a < " + std::to_string(n) + "; ++a) d[a] = " + L(0.0) + ";\n";
    if (r == 1) {
      c += "  h[0] = " + L(1.0) + ";\n";
    } else if (observer.premises_from_output()) {
      c += "  for (a = 0; a < " + std::to_string(n) + "; ++a) {\n    " + R + " s = " + L(0.0) + ";\n";
      c += "    for (j = 0; j < " + std::to_string(p) + "; ++j) s += " + N + "_Cpinv[a][j] * nu[j];\n";
      c += "    point[a] = xhat[a] + s;\n  }\n";
      c += "  " + N + "_premises(point, q);\n  " + N + "_memberships(q, h);\n";
    } else {
      c += "  " + N + "_premises(xhat, q);\n  " + N + "_memberships(q, h);\n";
    }
    c += rule_sum("xhat", "d", true);
  }
  if (m == 0 && !common) c += "  (void)u;\n";
  c += "}\n\n";

  // init and step (DiscreteObserver::step).
  c += "void " + N + "_init(" + N + "_state *s, const " + R + " xhat0[" + N + "_NX]) {\n  int a;\n";
  c += "  for (a = 0; a < " + N + "_NX; ++a) s->xhat[a] = xhat0[a];\n}\n\n";
  c += "void " + N + "_step(" + N + "_state *s, const " + R + (m == 0 ? " *u" : " u[" + N + "_NU]") + ", const " + R + " y[" +
       N + "_NY]) {\n";
  c += "  int a;\n  " + R + " k1[" + N + "_NX];\n";
  if (settings.method == verify::DiscreteMethod::Euler) {
    c += "  " + N + "_rhs(s->xhat, u, y, k1);\n";
    c += "  for (a = 0; a < " + N + "_NX; ++a) s->xhat[a] = s->xhat[a] + " + L(T) + " * k1[a];\n";
  } else {
    const std::string h2 = L(0.5 * T), h6 = L(T / 6.0);
    c += "  " + R + " k2[" + N + "_NX], k3[" + N + "_NX], k4[" + N + "_NX], stage[" + N + "_NX];\n";
    c += "  /* classical RK4 with u and y frozen at the start of the period; T/2 = " + h2 + ", T/6 = " + h6 + " */\n";
    c += "  " + N + "_rhs(s->xhat, u, y, k1);\n";
    c += "  for (a = 0; a < " + N + "_NX; ++a) stage[a] = s->xhat[a] + " + h2 + " * k1[a];\n";
    c += "  " + N + "_rhs(stage, u, y, k2);\n";
    c += "  for (a = 0; a < " + N + "_NX; ++a) stage[a] = s->xhat[a] + " + h2 + " * k2[a];\n";
    c += "  " + N + "_rhs(stage, u, y, k3);\n";
    c += "  for (a = 0; a < " + N + "_NX; ++a) stage[a] = s->xhat[a] + " + L(T) + " * k3[a];\n";
    c += "  " + N + "_rhs(stage, u, y, k4);\n";
    c += "  for (a = 0; a < " + N + "_NX; ++a)\n    s->xhat[a] = s->xhat[a] + " + h6 + " * (((k1[a] + " + L(2.0) +
         " * k2[a]) + " + L(2.0) + " * k3[a]) + k4[a]);\n";
  }
  c += "}\n";
  return {h, c};
}

}  // namespace tsobs::codegen
