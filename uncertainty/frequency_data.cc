#include "uncertainty/frequency_data.h"

#include <cmath>
#include <fstream>
#include <nlohmann/json.hpp>
#include <set>
#include <sstream>

#include "config/archive.h"

namespace adaptune::uncertainty {
namespace {

using Json = nlohmann::json;

struct Reader {
  std::string source;
  [[noreturn]] void Fail(const std::string& path,
                         const std::string& what) const {
    throw config::ConfigError(source + ": " + path + ": " + what);
  }
  double Number(const Json& j, const std::string& path) const {
    if (!j.is_number()) Fail(path, "expected a number");
    const double v = j.get<double>();
    if (!std::isfinite(v)) Fail(path, "expected a finite number");
    return v;
  }
  std::vector<double> Row(const Json& j, const std::string& path) const {
    if (!j.is_array()) Fail(path, "expected an array of numbers");
    std::vector<double> out;
    for (size_t i = 0; i < j.size(); ++i)
      out.push_back(Number(j[i], path + "[" + std::to_string(i) + "]"));
    return out;
  }
  void Keys(const Json& j,
            const std::string& path,
            const std::set<std::string>& allowed) const {
    if (!j.is_object()) Fail(path, "expected an object");
    for (const auto& [key, value] : j.items()) {
      if (!allowed.count(key)) Fail(path + "." + key, "unknown key");
    }
  }
  Matrix ComplexMatrix(const Json& j, const std::string& path) const {
    Keys(j, path, {"re", "im"});
    if (!j.contains("re") || !j.contains("im"))
      Fail(path, "needs \"re\" and \"im\"");
    const Json& re = j["re"];
    const Json& im = j["im"];
    if (!re.is_array() || !im.is_array() || re.size() != im.size())
      Fail(path, "\"re\" and \"im\" must be arrays of the same number of rows");
    const auto rows = static_cast<Eigen::Index>(re.size());
    Eigen::Index cols = -1;
    Matrix m;
    for (Eigen::Index r = 0; r < rows; ++r) {
      std::string at = "[";
      at += std::to_string(r);
      at += ']';
      const auto a = Row(re[r], path + ".re" + at),
                 b = Row(im[r], path + ".im" + at);
      if (a.size() != b.size() ||
          (cols >= 0 && static_cast<Eigen::Index>(a.size()) != cols))
        Fail(path + ".re" + at,
             "rows must all have the same length in re and im");
      if (cols < 0) {
        cols = static_cast<Eigen::Index>(a.size());
        m.resize(rows, cols);
      }
      for (Eigen::Index c = 0; c < cols; ++c) m(r, c) = Complex(a[c], b[c]);
    }
    if (rows == 0 || cols <= 0) Fail(path, "must not be empty");
    return m;
  }
  Vector ComplexVector(const Json& j, const std::string& path) const {
    Keys(j, path, {"re", "im"});
    if (!j.contains("re") || !j.contains("im"))
      Fail(path, "needs \"re\" and \"im\"");
    const auto a = Row(j["re"], path + ".re"), b = Row(j["im"], path + ".im");
    if (a.size() != b.size()) Fail(path, "\"re\" and \"im\" differ in length");
    Vector v(static_cast<Eigen::Index>(a.size()));
    for (size_t i = 0; i < a.size(); ++i) v(i) = Complex(a[i], b[i]);
    return v;
  }
};

Json ToJson(const Matrix& m) {
  Json re = Json::array(), im = Json::array();
  for (Eigen::Index r = 0; r < m.rows(); ++r) {
    Json a = Json::array(), b = Json::array();
    for (Eigen::Index c = 0; c < m.cols(); ++c) {
      a.push_back(m(r, c).real());
      b.push_back(m(r, c).imag());
    }
    re.push_back(a);
    im.push_back(b);
  }
  return {{"re", re}, {"im", im}};
}

Json ToJson(const Vector& v) {
  Json re = Json::array(), im = Json::array();
  for (Eigen::Index i = 0; i < v.size(); ++i) {
    re.push_back(v(i).real());
    im.push_back(v(i).imag());
  }
  return {{"re", re}, {"im", im}};
}

}  // namespace

FrequencyData ParseFrequencyData(const std::string& text,
                                 const std::string& source) {
  Reader rd{source};
  Json doc;
  try {
    doc = Json::parse(text);
  } catch (const Json::exception& e) {  // parse_error, or a number too large
    throw config::ConfigError(source + ": not JSON: " + e.what());
  }
  rd.Keys(doc, "document", {"blocks", "frequencies"});
  if (!doc.contains("blocks") || !doc["blocks"].is_array() ||
      doc["blocks"].empty())
    rd.Fail("blocks", "needs a non-empty array of [m, n] pairs");
  FrequencyData data;
  for (size_t i = 0; i < doc["blocks"].size(); ++i) {
    const std::string path = "blocks[" + std::to_string(i) + "]";
    const auto pair = rd.Row(doc["blocks"][i], path);
    if (pair.size() != 2 || pair[0] < 1 || pair[1] < 1 ||
        pair[0] != std::floor(pair[0]) || pair[1] != std::floor(pair[1]) ||
        pair[0] > 1000 || pair[1] > 1000)
      rd.Fail(path, "expected [m, n] with whole numbers from 1 to 1000");
    data.blocks.push_back(
        {static_cast<int>(pair[0]), static_cast<int>(pair[1])});
  }
  if (!doc.contains("frequencies") || !doc["frequencies"].is_array() ||
      doc["frequencies"].empty())
    rd.Fail("frequencies", "needs a non-empty array");
  for (size_t i = 0; i < doc["frequencies"].size(); ++i) {
    const std::string path = "frequencies[" + std::to_string(i) + "]";
    const Json& f = doc["frequencies"][i];
    rd.Keys(f, path,
            {"omega", "P11", "P12", "P21", "P22", "K", "r", "n", "y", "u"});
    for (const char* key : {"omega", "P11", "P12", "P21", "P22", "r", "y"}) {
      if (!f.contains(key)) rd.Fail(path, std::string("needs \"") + key + "\"");
    }
    FrequencyPoint p;
    p.omega = rd.Number(f["omega"], path + ".omega");
    if (!(p.omega >= 0.0)) rd.Fail(path + ".omega", "must be >= 0 rad/s");
    p.P.P11 = rd.ComplexMatrix(f["P11"], path + ".P11");
    p.P.P12 = rd.ComplexMatrix(f["P12"], path + ".P12");
    p.P.P21 = rd.ComplexMatrix(f["P21"], path + ".P21");
    p.P.P22 = rd.ComplexMatrix(f["P22"], path + ".P22");
    if (f.contains("K")) p.K = rd.ComplexMatrix(f["K"], path + ".K");
    p.r = rd.ComplexVector(f["r"], path + ".r");
    p.y = rd.ComplexVector(f["y"], path + ".y");
    if (f.contains("n")) p.n = rd.ComplexVector(f["n"], path + ".n");
    if (f.contains("u")) p.u = rd.ComplexVector(f["u"], path + ".u");
    if (p.K && p.u.size() == 0)
      rd.Fail(path, "a closed loop (K given) needs \"u\"");
    data.points.push_back(std::move(p));
  }
  return data;
}

FrequencyData LoadFrequencyDataFile(const std::string& path) {
  std::ifstream in(path);
  if (!in) throw config::ConfigError(path + ": cannot read the file");
  std::stringstream buffer;
  buffer << in.rdbuf();
  return ParseFrequencyData(buffer.str(), path);
}

std::string FrequencyDataToJson(const FrequencyData& data) {
  Json blocks = Json::array();
  for (const auto& b : data.blocks) blocks.push_back({b.m, b.n});
  Json points = Json::array();
  for (const auto& p : data.points) {
    Json f = {{"omega", p.omega},
              {"P11", ToJson(p.P.P11)},
              {"P12", ToJson(p.P.P12)},
              {"P21", ToJson(p.P.P21)},
              {"P22", ToJson(p.P.P22)}};
    if (p.K) f["K"] = ToJson(*p.K);
    f["r"] = ToJson(p.r);
    if (p.n.size() > 0) f["n"] = ToJson(p.n);
    f["y"] = ToJson(p.y);
    if (p.u.size() > 0) f["u"] = ToJson(p.u);
    points.push_back(f);
  }
  return Json{{"blocks", blocks}, {"frequencies", points}}.dump(1) + "\n";
}

FrequencyData ExampleData(bool closed_loop, std::vector<double>* delta_true) {
  // Nominal: two modes (1.5 and 4 rad/s, 2 % damping) seen by two actuators
  // and two colocated sensors with mode shapes phi_1 = [1, 0.6], phi_2 =
  // [0.5, -1]. Uncertainty: block 1 (1x1) a relative error of the first mode's
  // stiffness channel, block 2 (2x2) an output multiplicative error weighted
  // by W(s) = 0.2 (s + 1) / (s + 5). Delta_true: block 1 = 0.3 / (s / 2 + 1),
  // block 2 = [[0.25, 0.05], [-0.1, 0.15 e^(-0.2 s)]].
  FrequencyData data;
  data.blocks = {{1, 1}, {2, 2}};
  if (delta_true) delta_true->clear();
  const Complex j(0.0, 1.0);
  for (int i = 0; i < 30; ++i) {
    const double w = 0.1 * std::pow(300.0, i / 29.0);
    const Complex s = j * w;
    Eigen::Vector2cd phi1(1.0, 0.6), phi2(0.5, -1.0);
    const Complex g1 = 1.0 / (1.5 * 1.5 + 2.0 * 0.02 * 1.5 * s + s * s);
    const Complex g2 = 1.0 / (4.0 * 4.0 + 2.0 * 0.02 * 4.0 * s + s * s);
    const Matrix G =
        g1 * phi1 * phi1.transpose() + g2 * phi2 * phi2.transpose();
    const Complex W = 0.2 * (s + 1.0) / (s + 5.0);
    FrequencyPoint p;
    p.omega = w;
    p.P.P11 = Matrix::Zero(3, 3);
    p.P.P11(0, 0) = -0.1 * g1;  // the stiffness error feeds back on itself
    p.P.P12 = Matrix(3, 2);
    p.P.P12.row(0) = (0.5 * phi1.transpose()).eval();
    p.P.P12.bottomRows(2) = W * G;
    p.P.P21 = Matrix(2, 3);
    p.P.P21.col(0) = g1 * phi1;
    p.P.P21.rightCols(2) = Matrix::Identity(2, 2);
    p.P.P22 = G;
    Matrix Delta = Matrix::Zero(3, 3);
    Delta(0, 0) = 0.3 / (s / 2.0 + 1.0);
    Delta(1, 1) = 0.25;
    Delta(1, 2) = 0.05;
    Delta(2, 1) = -0.1;
    Delta(2, 2) = 0.15 * std::exp(-0.2 * s);
    p.r = Vector(2);
    p.r << Complex(1.0, 0.0),
        Complex(0.0, 0.5);  // a two-channel multisine line
    if (closed_loop) {
      Matrix K(2, 2);
      K << -2.0, 0.0, 0.0, -1.0;  // static output feedback (stable loop)
      p.K = K;
      Vector rn(4);
      rn << p.r, Vector::Zero(2);
      const Vector yu = PerturbedT(p.P, K, Delta) * rn;
      p.y = yu.head(2);
      p.u = yu.tail(2);
    } else {
      p.y = UpperLft(p.P, Delta) * p.r;
    }
    if (delta_true) delta_true->push_back(SigmaMax(Delta));
    data.points.push_back(std::move(p));
  }
  return data;
}

}  // namespace adaptune::uncertainty
