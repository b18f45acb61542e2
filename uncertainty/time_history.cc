#include "uncertainty/time_history.h"

#include <charconv>
#include <cmath>
#include <fstream>
#include <map>
#include <numbers>
#include <set>
#include <sstream>

#include "uncertainty/dft.h"

namespace adaptune::uncertainty {
namespace {

void RequireSize(config::Archive* a,
                 const char* key,
                 const std::vector<double>& v,
                 size_t size,
                 const std::string& shape) {
  if (v.size() != size) {
    a->Fail(key, "needs " + std::to_string(size) + " numbers (" + shape +
                     ", row-major), got " + std::to_string(v.size()));
  }
  for (double x : v) {
    if (!std::isfinite(x)) a->Fail(key, "entries must be finite");
  }
}

std::string Dims(int r, int c) {
  return std::to_string(r) + " x " + std::to_string(c);
}

void CheckShapes(config::Archive* a,
                 const StateSpaceModel& m,
                 int outputs,
                 int inputs) {
  const auto n = static_cast<size_t>(m.states);
  RequireSize(a, "A", m.A, n * n, Dims(m.states, m.states));
  RequireSize(a, "B", m.B, n * inputs, Dims(m.states, inputs));
  RequireSize(a, "C", m.C, outputs * n, Dims(outputs, m.states));
  RequireSize(a, "D", m.D, static_cast<size_t>(outputs) * inputs,
              Dims(outputs, inputs));
}

// "r1", "y2", ... (built with +=: GCC 12 warns falsely on "r" + string).
std::string Column(char prefix, int index) {
  std::string name(1, prefix);
  name += std::to_string(index);
  return name;
}

Eigen::MatrixXd RowMajor(const std::vector<double>& v, int rows, int cols) {
  Eigen::MatrixXd m(rows, cols);
  for (int i = 0; i < rows; ++i)
    for (int j = 0; j < cols; ++j)
      m(i, j) = v[static_cast<size_t>(i) * cols + j];
  return m;
}

std::vector<double> Flat(const Eigen::MatrixXd& m) {
  std::vector<double> v;
  for (int i = 0; i < m.rows(); ++i)
    for (int j = 0; j < m.cols(); ++j) v.push_back(m(i, j));
  return v;
}

}  // namespace

void StateSpaceModel::Serialize(config::Archive* a) {
  a->Visit("states", &states, "number of states (0: a static gain D)");
  a->Visit("A", &A, "state matrix, row-major");
  a->Visit("B", &B, "input matrix, row-major");
  a->Visit("C", &C, "output matrix, row-major");
  a->Visit("D", &D, "feedthrough, row-major");
  if (states < 0 || states > 1000) a->Fail("states", "must be 0 to 1000");
}

Matrix StateSpaceModel::TransferAt(Complex point,
                                   int outputs,
                                   int inputs) const {
  Matrix G = RowMajor(D, outputs, inputs).cast<Complex>();
  if (states == 0) return G;
  const Matrix Am = RowMajor(A, states, states).cast<Complex>();
  const Matrix Bm = RowMajor(B, states, inputs).cast<Complex>();
  const Matrix Cm = RowMajor(C, outputs, states).cast<Complex>();
  const Matrix zI_A = point * Matrix::Identity(states, states) - Am;
  return G + Cm * zI_A.partialPivLu().solve(Bm);
}

void PlantModel::Serialize(config::Archive* a) {
  a->Visit("name", &name, "the model's name");
  a->Visit("domain", &domain,
           "discrete (evaluated at z = exp(j omega h)) or continuous (s = j "
           "omega)");
  a->Visit("sample_time", &sample_time, "s, the record's sampling period h");
  a->Visit("n_eta", &n_eta, "uncertainty inputs eta (rows of P11)");
  a->Visit("n_xi", &n_xi, "uncertainty outputs xi (columns of P11)");
  a->Visit("n_y", &n_y, "measured outputs");
  a->Visit("n_u", &n_u, "plant inputs");
  a->VisitArray<BlockSize>(
      "blocks", &blocks,
      [](config::Archive* b, BlockSize* s) {
        b->Visit("m", &s->m, "rows of Delta_j (its xi outputs)");
        b->Visit("n", &s->n, "columns of Delta_j (its eta inputs)");
        if (s->m < 1 || s->n < 1) b->Fail("m", "block sizes must be 1 or more");
      },
      "the uncertainty blocks, in order: Delta = diag(Delta_1, ...)");
  if (domain != "discrete" && domain != "continuous")
    a->Fail("domain", "must be \"discrete\" or \"continuous\"");
  if (!(sample_time > 0.0) || !std::isfinite(sample_time))
    a->Fail("sample_time", "must be a positive number of seconds");
  for (auto [key, v] : {std::pair{"n_eta", n_eta}, std::pair{"n_xi", n_xi},
                        std::pair{"n_y", n_y}, std::pair{"n_u", n_u}}) {
    if (v < 1 || v > 1000) a->Fail(key, "must be 1 to 1000");
  }
  int m = 0, n = 0;
  for (const auto& b : blocks) {
    m += b.m;
    n += b.n;
  }
  if (blocks.empty()) a->Fail("blocks", "needs at least one [[blocks]] table");
  if (m != n_xi || n != n_eta) {
    a->Fail("blocks", "the blocks' sizes add up to " + std::to_string(m) +
                          " x " + std::to_string(n) + ", n_xi x n_eta is " +
                          std::to_string(n_xi) + " x " + std::to_string(n_eta));
  }
  struct PlantView {
    PlantModel* p;
    void Serialize(config::Archive* a) {
      p->plant.Serialize(a);
      CheckShapes(a, p->plant, p->n_eta + p->n_y, p->n_xi + p->n_u);
    }
  } plant_view{this};
  a->VisitTable("plant", &plant_view,
                "the augmented plant: inputs [xi; u], outputs [eta; y]");
  struct ControllerView {
    PlantModel* p;
    void Serialize(config::Archive* a) {
      if (a->is_reader()) p->has_controller = true;
      p->controller.Serialize(a);
      CheckShapes(a, p->controller, p->n_u, p->n_y);
    }
  } controller_view{this};
  a->VisitTable("controller", &controller_view,
                "u = K y + r; absent: open loop (u = r)");
}

PlantModel ParsePlantModel(const std::string& text, const std::string& source) {
  PlantModel m;
  config::ReadToml(text, source, [&m](config::Archive* a) { m.Serialize(a); });
  return m;
}

PlantModel LoadPlantModelFile(const std::string& path) {
  PlantModel m;
  config::ReadTomlFile(path, [&m](config::Archive* a) { m.Serialize(a); });
  return m;
}

std::string PlantModelToToml(const PlantModel& model) {
  PlantModel copy = model;
  std::set<std::string> omit;
  if (!model.has_controller) omit.insert("controller");
  return "# adaptune augmented plant for `adaptune mnmv --plant FILE --data "
         "FILE.csv`\n" +
         config::WriteToml([&copy](config::Archive* a) { copy.Serialize(a); },
                           omit);
}

TimeHistory ParseTimeHistoryCsv(const std::string& text,
                                const std::string& source,
                                int n_u,
                                int n_y) {
  std::istringstream in(text);
  std::string line;
  int line_no = 0;
  auto fail = [&](const std::string& what) -> void {
    throw config::ConfigError(source + ":" + std::to_string(line_no) + ": " +
                              what);
  };
  auto split = [](const std::string& s) {
    std::vector<std::string> cells;
    std::string cell;
    std::istringstream row(s);
    while (std::getline(row, cell, ',')) {
      while (!cell.empty() && (cell.back() == ' ' || cell.back() == '\r'))
        cell.pop_back();
      size_t b = 0;
      while (b < cell.size() && cell[b] == ' ') ++b;
      cells.push_back(cell.substr(b));
    }
    return cells;
  };
  if (!std::getline(in, line)) {
    line_no = 1;
    fail("empty file: expected a header row");
  }
  line_no = 1;
  const auto header = split(line);
  std::map<std::string, int> column;
  for (int i = 0; i < static_cast<int>(header.size()); ++i) {
    if (!column.emplace(header[i], i).second)
      fail("column '" + header[i] + "' appears twice");
  }
  std::set<std::string> expected = {"t"};
  for (int i = 1; i <= n_u; ++i) expected.insert(Column('r', i));
  for (int i = 1; i <= n_u; ++i) expected.insert(Column('u', i));
  for (int i = 1; i <= n_y; ++i) expected.insert(Column('y', i));
  if (header.empty() || header[0] != "t")
    fail("the first column must be t (s)");
  for (const auto& h : header) {
    if (!expected.count(h))
      fail("unknown column '" + h + "' (expected t, r1..r" +
           std::to_string(n_u) + ", u1..u" + std::to_string(n_u) + ", y1..y" +
           std::to_string(n_y) + ")");
  }
  const bool has_u = column.count("u1") > 0;
  for (const auto& e : expected) {
    if (e[0] == 'u' && !has_u) continue;
    if (!column.count(e)) fail("missing column '" + e + "'");
  }
  std::vector<std::vector<double>> rows;
  while (std::getline(in, line)) {
    ++line_no;
    if (line.empty() || line == "\r") continue;
    const auto cells = split(line);
    if (cells.size() != header.size())
      fail("expected " + std::to_string(header.size()) + " cells, got " +
           std::to_string(cells.size()));
    std::vector<double> v;
    for (size_t i = 0; i < cells.size(); ++i) {
      char* end = nullptr;
      const double x = std::strtod(cells[i].c_str(), &end);
      if (cells[i].empty() || *end != '\0' || !std::isfinite(x))
        fail("column '" + header[i] + "': not a finite number: '" + cells[i] +
             "'");
      v.push_back(x);
    }
    rows.push_back(std::move(v));
  }
  if (rows.size() < 4) fail("needs at least 4 samples");
  TimeHistory h;
  const auto N = static_cast<Eigen::Index>(rows.size());
  h.r.resize(N, n_u);
  h.u.resize(has_u ? N : 0, n_u);
  h.y.resize(N, n_y);
  const double step = rows[1][0] - rows[0][0];
  for (Eigen::Index k = 0; k < N; ++k) {
    const auto& row = rows[static_cast<size_t>(k)];
    h.t.push_back(row[0]);
    if (k > 0 &&
        std::abs(row[0] - rows[k - 1][0] - step) > 1e-6 * std::abs(step)) {
      line_no = static_cast<int>(k) + 2;
      fail(
          "the time steps are not even (the DFT needs equally spaced samples)");
    }
    for (int i = 0; i < n_u; ++i) {
      h.r(k, i) = row[column.at(Column('r', i + 1))];
      if (has_u) h.u(k, i) = row[column.at(Column('u', i + 1))];
    }
    for (int i = 0; i < n_y; ++i)
      h.y(k, i) = row[column.at(Column('y', i + 1))];
  }
  if (!(step > 0.0)) {
    line_no = 3;
    fail("time must increase");
  }
  return h;
}

TimeHistory LoadTimeHistoryCsv(const std::string& path, int n_u, int n_y) {
  std::ifstream in(path);
  if (!in) throw config::ConfigError(path + ": cannot read the file");
  std::stringstream buffer;
  buffer << in.rdbuf();
  return ParseTimeHistoryCsv(buffer.str(), path, n_u, n_y);
}

std::string TimeHistoryToCsv(const TimeHistory& h) {
  std::string out = "t";
  const auto n_u = h.r.cols(), n_y = h.y.cols();
  const bool has_u = h.u.rows() > 0;
  for (int i = 1; i <= n_u; ++i) out += ',', out += Column('r', i);
  if (has_u)
    for (int i = 1; i <= n_u; ++i) out += ',', out += Column('u', i);
  for (int i = 1; i <= n_y; ++i) out += ',', out += Column('y', i);
  out += '\n';
  auto put = [&out](double x) {  // the shortest text that reads back exactly
    char buffer[32];
    out.append(buffer, std::to_chars(buffer, buffer + sizeof(buffer), x).ptr);
  };
  for (size_t k = 0; k < h.t.size(); ++k) {
    const auto K = static_cast<Eigen::Index>(k);
    put(h.t[k]);
    for (Eigen::Index i = 0; i < n_u; ++i) out += ',', put(h.r(K, i));
    if (has_u)
      for (Eigen::Index i = 0; i < n_u; ++i) out += ',', put(h.u(K, i));
    for (Eigen::Index i = 0; i < n_y; ++i) out += ',', put(h.y(K, i));
    out += '\n';
  }
  return out;
}

FrequencyData FrequencyDataFromTimeHistory(const PlantModel& model,
                                           const TimeHistory& h,
                                           double threshold,
                                           const std::string& source) {
  const auto N = static_cast<Eigen::Index>(h.t.size());
  const double step = h.t[1] - h.t[0];
  if (std::abs(step - model.sample_time) > 1e-6 * model.sample_time) {
    throw config::ConfigError(source + ": the record is sampled every " +
                              std::to_string(step) +
                              " s, the model's sample_time is " +
                              std::to_string(model.sample_time) + " s");
  }
  if (model.has_controller && h.u.rows() == 0)
    throw config::ConfigError(source + ": a closed loop record needs u1..u" +
                              std::to_string(model.n_u));
  // The transform of every column once, in O(N log N) (uncertainty/dft.h);
  // dft(x, k) is bin k of each column.
  auto transform = [](const Eigen::MatrixXd& x) {
    std::vector<std::vector<Complex>> columns;
    for (Eigen::Index c = 0; c < x.cols(); ++c) {
      std::vector<double> column(x.col(c).data(), x.col(c).data() + x.rows());
      columns.push_back(Dft(column));
    }
    return columns;
  };
  const auto Fr = transform(h.r), Fy = transform(h.y), Fu = transform(h.u);
  auto dft = [](const std::vector<std::vector<Complex>>& columns,
                Eigen::Index k) {
    Vector out(static_cast<Eigen::Index>(columns.size()));
    for (size_t c = 0; c < columns.size(); ++c)
      out(static_cast<Eigen::Index>(c)) = columns[c][static_cast<size_t>(k)];
    return out;
  };
  std::vector<Vector> R;
  double largest = 0.0;
  for (Eigen::Index k = 1; k <= N / 2; ++k) {
    R.push_back(dft(Fr, k));
    largest = std::max(largest, R.back().norm());
  }
  FrequencyData data;
  data.blocks = model.blocks;
  const int rows = model.n_eta + model.n_y, cols = model.n_xi + model.n_u;
  for (Eigen::Index k = 1; k <= N / 2; ++k) {
    const Vector& r = R[static_cast<size_t>(k - 1)];
    if (!(r.norm() > threshold * largest)) continue;
    data.points.emplace_back();
    FrequencyPoint& p = data.points.back();
    p.omega = 2.0 * std::numbers::pi * static_cast<double>(k) /
              (static_cast<double>(N) * model.sample_time);
    const Complex at = model.domain == "discrete"
                           ? std::polar(1.0, p.omega * model.sample_time)
                           : Complex(0.0, p.omega);
    const Matrix G = model.plant.TransferAt(at, rows, cols);
    p.P.P11 = G.topLeftCorner(model.n_eta, model.n_xi);
    p.P.P12 = G.topRightCorner(model.n_eta, model.n_u);
    p.P.P21 = G.bottomLeftCorner(model.n_y, model.n_xi);
    p.P.P22 = G.bottomRightCorner(model.n_y, model.n_u);
    if (model.has_controller)
      p.K = model.controller.TransferAt(at, model.n_u, model.n_y);
    p.r = r;
    p.y = dft(Fy, k);
    if (h.u.rows() > 0) p.u = dft(Fu, k);
  }
  if (data.points.empty())
    throw config::ConfigError(source + ": no excited frequency in the record");
  return data;
}

namespace {

// The example's true system, constant real Delta, simulated in discrete time.
struct ExampleSystem {
  PlantModel model;
  Eigen::MatrixXd A, B, C, D, K, Delta;
};

ExampleSystem MakeExample() {
  ExampleSystem e;
  PlantModel& m = e.model;
  m.name = "two-mode example";
  m.domain = "discrete";
  m.sample_time = 0.05;
  m.n_eta = 3;
  m.n_xi = 3;
  m.n_y = 2;
  m.n_u = 2;
  m.blocks = {{1, 1}, {2, 2}};
  // Two lightly damped modes (1.5 and 4 rad/s) as rotations with decay.
  e.A = Eigen::MatrixXd::Zero(4, 4);
  const double h = m.sample_time;
  for (int i = 0; i < 2; ++i) {
    const double w = i == 0 ? 1.5 : 4.0, rho = std::exp(-0.03 * w * h);
    e.A.block(2 * i, 2 * i, 2, 2) << rho * std::cos(w * h),
        -rho * std::sin(w * h), rho * std::sin(w * h), rho * std::cos(w * h);
  }
  // Inputs [xi1, xi2, xi3, u1, u2]; outputs [eta1, eta2, eta3, y1, y2].
  e.B = Eigen::MatrixXd(4, 5);
  e.B << 0.05, 0.0, 0.0, 0.05, 0.03,  //
      0.0, 0.0, 0.0, 0.0, 0.0,        //
      0.0, 0.0, 0.0, 0.02, -0.04,     //
      0.0, 0.0, 0.0, 0.0, 0.0;
  e.C = Eigen::MatrixXd(5, 4);
  e.C << 1.0, 0.2, 0.0, 0.0,  //
      0.5, 0.1, 0.3, 0.0,     //
      0.0, 0.0, 0.4, 0.2,     //
      1.0, 0.0, 0.5, 0.0,     //
      0.6, 0.0, -1.0, 0.0;
  e.D = Eigen::MatrixXd::Zero(5, 5);
  e.D.block(1, 3, 2, 2) << 0.1, 0.0, 0.0, 0.1;  // eta2,3 see u directly
  e.D.block(3, 1, 2, 2) = Eigen::MatrixXd::Identity(2, 2);  // y = ... + xi2,3
  e.K = Eigen::MatrixXd(2, 2);
  e.K << -0.5, 0.0, 0.0, -0.3;
  e.Delta = Eigen::MatrixXd::Zero(3, 3);
  e.Delta(0, 0) = 0.2;
  e.Delta.block(1, 1, 2, 2) << 0.1, 0.05, -0.05, 0.12;
  m.plant.states = 4;
  m.plant.A = Flat(e.A);
  m.plant.B = Flat(e.B);
  m.plant.C = Flat(e.C);
  m.plant.D = Flat(e.D);
  m.has_controller = true;
  m.controller.states = 0;
  m.controller.D = Flat(e.K);
  return e;
}

}  // namespace

PlantModel ExamplePlantModel() { return MakeExample().model; }

TimeHistory ExampleTimeHistory(double* delta_true) {
  const ExampleSystem e = MakeExample();
  if (delta_true) {
    Eigen::JacobiSVD<Eigen::MatrixXd> svd(e.Delta);
    *delta_true = svd.singularValues()(0);
  }
  // Per step, [xi; y; u] solve xi = Delta (C_eta x + D_eta u),
  // y = C_y x + D_y_xi xi + D_y_u u, u = K y + r.
  const int period = 200, periods = 40;
  const Eigen::MatrixXd Ce = e.C.topRows(3), Cy = e.C.bottomRows(2);
  const Eigen::MatrixXd De_xi = e.D.topLeftCorner(3, 3),
                        De_u = e.D.topRightCorner(3, 2);
  const Eigen::MatrixXd Dy_xi = e.D.bottomLeftCorner(2, 3),
                        Dy_u = e.D.bottomRightCorner(2, 2);
  Eigen::MatrixXd M = Eigen::MatrixXd::Identity(7, 7);
  M.block(0, 0, 3, 3) -= e.Delta * De_xi;
  M.block(0, 5, 3, 2) = -e.Delta * De_u;
  M.block(3, 0, 2, 3) = -Dy_xi;
  M.block(3, 5, 2, 2) = -Dy_u;
  M.block(5, 3, 2, 2) = -e.K;
  const auto lu = M.partialPivLu();
  Eigen::VectorXd x = Eigen::VectorXd::Zero(4);
  TimeHistory h;
  h.r.resize(period, 2);
  h.u.resize(period, 2);
  h.y.resize(period, 2);
  for (int n = 0; n < period * periods; ++n) {
    Eigen::Vector2d r = Eigen::Vector2d::Zero();
    for (int k = 1; k <= 12; ++k) {  // lines 1..12 of the period, two phases
      const double a = 2.0 * std::numbers::pi * k * n / period;
      r(0) += 0.3 * std::cos(a + 0.7 * k * k);
      r(1) += 0.2 * std::sin(a + 1.3 * k);
    }
    Eigen::VectorXd rhs(7);
    rhs << e.Delta * Ce * x, Cy * x, r;
    const Eigen::VectorXd s = lu.solve(rhs);  // [xi; y; u]
    const int k = n - period * (periods - 1);
    if (k >= 0) {
      h.t.push_back(k * e.model.sample_time);
      h.r.row(k) = r.transpose();
      h.y.row(k) = s.segment(3, 2).transpose();
      h.u.row(k) = s.segment(5, 2).transpose();
    }
    Eigen::VectorXd in(5);
    in << s.head(3), s.tail(2);
    x = e.A * x + e.B * in;
  }
  return h;
}

}  // namespace adaptune::uncertainty
