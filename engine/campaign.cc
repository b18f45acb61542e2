#include "engine/campaign.h"

#include <signal.h>
#include <sys/mman.h>
#include <sys/wait.h>
#include <unistd.h>

#include <algorithm>
#include <atomic>
#include <chrono>
#include <cmath>
#include <cstdio>
#include <filesystem>
#include <fstream>
#include <map>
#include <optional>
#include <random>
#include <set>
#include <sstream>
#include <thread>

#include "config/archive.h"
#include "config/toml.h"
#include "engine/interrupt.h"

namespace adaptune::engine {
namespace {

using config::ConfigError;

std::string Where(const std::string& source, const toml::source_region& r) {
  if (!r.begin) return source + ": ";
  return source + ":" + std::to_string(r.begin.line) + ":" +
         std::to_string(r.begin.column) + ": ";
}

// The keys of a table in file order (toml++ keeps them sorted).
std::vector<std::string> KeysInFileOrder(const toml::table& t) {
  std::vector<std::pair<std::pair<uint32_t, uint32_t>, std::string>> keys;
  for (const auto& [k, v] : t) {
    const auto& b = k.source().begin;
    keys.push_back({{b.line, b.column}, std::string(k.str())});
  }
  std::sort(keys.begin(), keys.end());
  std::vector<std::string> out;
  for (auto& [position, k] : keys) out.push_back(std::move(k));
  return out;
}

void OnlyKeys(const toml::table& t,
              const std::vector<std::string>& allowed,
              const std::string& where,
              const std::string& source) {
  for (const auto& [k, v] : t) {
    if (std::find(allowed.begin(), allowed.end(), k.str()) == allowed.end()) {
      std::string list;
      for (const auto& a : allowed) list += (list.empty() ? "" : ", ") + a;
      throw ConfigError(Where(source, k.source()) + "unknown key '" +
                        (where.empty() ? "" : where + ".") +
                        std::string(k.str()) + "' (expected one of: " + list +
                        ")");
    }
  }
}

double Number(const toml::node& n,
              const std::string& key,
              const std::string& source) {
  if (const auto v = n.value<double>(); v && n.is_number()) {
    if (!std::isfinite(*v))
      throw ConfigError(Where(source, n.source()) + "key '" + key +
                        "' is not a finite number");
    return *v;
  }
  throw ConfigError(Where(source, n.source()) + "key '" + key +
                    "' must be a number");
}

// One step of a key path: a table key, then any [index]es.
struct PathStep {
  std::string key;
  std::vector<size_t> indices;
};

std::vector<PathStep> SplitPath(const std::string& path) {
  std::vector<PathStep> steps;
  std::string part;
  std::istringstream in(path);
  while (std::getline(in, part, '.')) {
    PathStep s;
    const auto bracket = part.find('[');
    s.key = part.substr(0, bracket);
    for (size_t at = bracket; at != std::string::npos;) {
      const auto close = part.find(']', at);
      if (close == std::string::npos)
        throw std::invalid_argument("an unclosed [ in '" + path + "'");
      const std::string index = part.substr(at + 1, close - at - 1);
      if (index.empty() ||
          index.find_first_not_of("0123456789") != std::string::npos)
        throw std::invalid_argument("'" + index + "' is not an index in '" +
                                    path + "'");
      s.indices.push_back(std::stoul(index));
      at = part.find('[', close);
      if (at != std::string::npos && at != close + 1)
        throw std::invalid_argument("text between ] and [ in '" + path + "'");
    }
    if (s.key.empty())
      throw std::invalid_argument("an empty key in '" + path + "'");
    steps.push_back(std::move(s));
  }
  if (steps.empty()) throw std::invalid_argument("an empty key path");
  return steps;
}

// Sets the number at `path` of the region `root` to `value`; the base region
// must hold a number there. Why not, as text ("" when done).
std::string SetNumber(toml::table* root,
                      const std::string& path,
                      double value) {
  std::vector<PathStep> steps;
  try {
    steps = SplitPath(path);
  } catch (const std::invalid_argument& e) {
    return e.what();
  }
  toml::node* parent = root;
  toml::node* node = nullptr;
  toml::table* owner_table = nullptr;  // where `node` sits
  toml::array* owner_array = nullptr;
  std::string owner_key;
  size_t owner_index = 0;
  std::string at;
  for (const auto& s : steps) {
    toml::table* table = parent->as_table();
    if (table == nullptr)
      return "the base region's '" + at + "' is not a table";
    node = table->get(s.key);
    owner_table = table;
    owner_array = nullptr;
    owner_key = s.key;
    at += (at.empty() ? "" : ".") + s.key;
    if (node == nullptr) return "the base region has no '" + at + "'";
    for (size_t i : s.indices) {
      toml::array* array = node->as_array();
      if (array == nullptr)
        return "the base region's '" + at + "' is not an array";
      if (i >= array->size())
        return "the base region's '" + at + "' has " +
               std::to_string(array->size()) + " entries, not an index " +
               std::to_string(i);
      node = array->get(i);
      owner_array = array;
      owner_index = i;
      at.append("[").append(std::to_string(i)).append("]");
    }
    parent = node;
  }
  if (!node->is_number())
    return "the base region's '" + at + "' is not a number";
  if (auto* i = node->as_integer();
      i != nullptr && value == std::floor(value)) {
    *i = static_cast<int64_t>(value);
  } else if (owner_array != nullptr) {
    owner_array->replace(
        owner_array->cbegin() + static_cast<ptrdiff_t>(owner_index), value);
  } else {
    owner_table->insert_or_assign(owner_key, value);
  }
  return "";
}

// Deterministic samples on every platform: mt19937_64 is fixed by the
// standard, the transforms are written out here (the library's distributions
// are not).
class Sampler {
 public:
  explicit Sampler(uint64_t seed) : g_(seed) {}
  double Uniform() {  // [0, 1)
    return static_cast<double>(g_() >> 11) * 0x1.0p-53;
  }
  double Normal() {  // Box-Muller, one of the pair
    const double u1 = 1.0 - Uniform(), u2 = Uniform();
    return std::sqrt(-2.0 * std::log(u1)) * std::cos(2.0 * M_PI * u2);
  }

 private:
  std::mt19937_64 g_;
};

struct Distribution {
  std::string key, kind;
  double a = 0.0, b = 0.0;  // low, high or mean, std
};

}  // namespace

Campaign ParseCampaign(const std::string& text,
                       const std::string& source,
                       const std::string& directory) {
  toml::table doc;
  try {
    doc = toml::parse(text, source);
  } catch (const toml::parse_error& e) {
    throw ConfigError(Where(source, e.source()) + std::string(e.description()));
  }
  OnlyKeys(doc,
           {"name", "description", "base", "search", "variations", "grid",
            "monte_carlo"},
           "", source);
  Campaign c;
  c.source = source;
  const auto name = doc["name"].value<std::string>();
  if (!name || name->empty())
    throw ConfigError(
        source + ": key 'name' (the campaign's name, a string) is missing");
  c.name = *name;
  c.description = doc["description"].value_or(std::string());
  const auto base = doc["base"].value<std::string>();
  if (!base)
    throw ConfigError(
        source + ": key 'base' (a region file, or \"builtin\") is missing");

  adaptive::Region base_region;
  if (*base == "builtin") {
    base_region = adaptive::DefaultAntennaRegion();
  } else {
    const auto path = std::filesystem::path(*base).is_absolute()
                          ? std::filesystem::path(*base)
                          : std::filesystem::path(directory) / *base;
    base_region = adaptive::LoadRegionFile(path.string());
  }
  adaptive::ValidateRegion(base_region);
  const std::string base_text = adaptive::RegionToToml(base_region);

  // The campaign's [search] over each region's (set into each below).
  if (const auto* s = doc["search"].as_table()) {
    OnlyKeys(*s,
             {"strategy", "max_evals", "initial_step", "pi_tolerance",
              "step_tolerance", "restarts"},
             "search", source);
  } else if (doc.contains("search")) {
    throw ConfigError(Where(source, doc["search"].node()->source()) +
                      "key 'search' must be a table");
  }

  // The variations: (suffix, [(key, value)], where it was declared).
  struct Variation {
    std::string suffix;
    std::vector<std::pair<std::string, double>> keys;
    toml::source_region where;
  };
  std::vector<Variation> variations;
  if (const auto* list = doc["variations"].as_array()) {
    int k = 0;
    for (const auto& item : *list) {
      ++k;
      const auto* t = item.as_table();
      if (t == nullptr)
        throw ConfigError(Where(source, item.source()) +
                          "each [[variations]] entry is a table");
      OnlyKeys(*t, {"name", "set"}, "variations", source);
      Variation v{t->get("name") ? (*t)["name"].value_or(std::string())
                                 : "l" + std::to_string(k),
                  {},
                  item.source()};
      if (v.suffix.empty())
        throw ConfigError(Where(source, item.source()) +
                          "key 'variations.name' must be a non-empty string");
      const auto* set = (*t)["set"].as_table();
      if (set == nullptr || set->empty())
        throw ConfigError(
            Where(source, item.source()) +
            "key 'variations.set' must be a table of KEY = number");
      for (const auto& key : KeysInFileOrder(*set))
        v.keys.emplace_back(
            key, Number(*set->get(key), "variations.set." + key, source));
      variations.push_back(std::move(v));
    }
  } else if (doc.contains("variations")) {
    throw ConfigError(
        source +
        ": key 'variations' must be an array of tables ([[variations]])");
  }
  if (const auto* grid = doc["grid"].as_table()) {
    std::vector<std::string> keys = KeysInFileOrder(*grid);
    std::vector<std::vector<double>> axes;
    for (const auto& key : keys) {
      const auto* values = grid->get(key)->as_array();
      if (values == nullptr || values->empty())
        throw ConfigError(Where(source, grid->get(key)->source()) +
                          "key 'grid." + key +
                          "' must be a non-empty array of numbers");
      std::vector<double> axis;
      for (const auto& v : *values)
        axis.push_back(Number(v, "grid." + key, source));
      axes.push_back(std::move(axis));
    }
    if (keys.empty()) throw ConfigError(source + ": [grid] has no keys");
    std::vector<size_t> index(keys.size(), 0);
    while (true) {
      Variation v{"g", {}, grid->source()};
      for (size_t i = 0; i < keys.size(); ++i) {
        if (i > 0) v.suffix += '-';  // appended: GCC 12 warns (-Wrestrict)
        v.suffix += std::to_string(index[i]);  // on "-" + std::string&&
        v.keys.emplace_back(keys[i], axes[i][index[i]]);
      }
      variations.push_back(std::move(v));
      size_t i = keys.size();
      while (i > 0 && ++index[i - 1] == axes[i - 1].size()) index[--i] = 0;
      if (i == 0) break;
    }
  } else if (doc.contains("grid")) {
    throw ConfigError(source +
                      ": key 'grid' must be a table of KEY = [values]");
  }
  if (const auto* mc = doc["monte_carlo"].as_table()) {
    OnlyKeys(*mc, {"count", "seed", "keys"}, "monte_carlo", source);
    const auto count = (*mc)["count"].value<int64_t>();
    const auto seed = (*mc)["seed"].value<int64_t>();
    const auto* keys = (*mc)["keys"].as_table();
    if (!count || *count < 1 || *count > 100000)
      throw ConfigError(
          Where(source, mc->source()) +
          "key 'monte_carlo.count' must be an integer from 1 to 100000");
    if (!seed)
      throw ConfigError(Where(source, mc->source()) +
                        "key 'monte_carlo.seed' (an integer) is missing");
    if (keys == nullptr || keys->empty())
      throw ConfigError(Where(source, mc->source()) +
                        "key 'monte_carlo.keys' must be a table of KEY = "
                        "{distribution, ...}");
    std::vector<Distribution> ds;
    for (const auto& key : KeysInFileOrder(*keys)) {
      const std::string at = "monte_carlo.keys." + key;
      const auto* d = keys->get(key)->as_table();
      if (d == nullptr)
        throw ConfigError(Where(source, keys->get(key)->source()) + "key '" +
                          at + "' must be a table {distribution = ..., ...}");
      const std::string kind = (*d)["distribution"].value_or(std::string());
      Distribution dist{key, kind};
      auto need = [&](const char* name) {
        const auto* n = d->get(name);
        if (n == nullptr)
          throw ConfigError(Where(source, d->source()) + "key '" + at + "." +
                            name + "' is missing");
        return Number(*n, at + "." + name, source);
      };
      if (kind == "uniform" || kind == "log-uniform") {
        OnlyKeys(*d, {"distribution", "low", "high"}, at, source);
        dist.a = need("low");
        dist.b = need("high");
        if (!(dist.a < dist.b) || (kind == "log-uniform" && !(dist.a > 0.0)))
          throw ConfigError(Where(source, d->source()) + "key '" + at +
                            "': low < high needed" +
                            (kind == "log-uniform" ? ", both > 0" : ""));
      } else if (kind == "normal") {
        OnlyKeys(*d, {"distribution", "mean", "std"}, at, source);
        dist.a = need("mean");
        dist.b = need("std");
        if (!(dist.b > 0.0))
          throw ConfigError(Where(source, d->source()) + "key '" + at +
                            ".std' must be positive");
      } else {
        throw ConfigError(
            Where(source, d->source()) + "key '" + at +
            ".distribution' must be uniform, normal or log-uniform");
      }
      ds.push_back(dist);
    }
    Sampler sampler(static_cast<uint64_t>(*seed));
    for (int64_t k = 1; k <= *count; ++k) {
      Variation v{"mc" + std::to_string(k), {}, mc->source()};
      for (const auto& d : ds) {
        double x = 0.0;
        if (d.kind == "uniform") x = d.a + (d.b - d.a) * sampler.Uniform();
        if (d.kind == "log-uniform")
          x = std::exp(std::log(d.a) +
                       (std::log(d.b) - std::log(d.a)) * sampler.Uniform());
        if (d.kind == "normal") x = d.a + d.b * sampler.Normal();
        v.keys.emplace_back(d.key, x);
      }
      variations.push_back(std::move(v));
    }
  } else if (doc.contains("monte_carlo")) {
    throw ConfigError(source + ": key 'monte_carlo' must be a table");
  }
  if (variations.empty())
    throw ConfigError(
        source +
        ": no regions: give [[variations]], a [grid] or [monte_carlo]");

  // Each variation as a region: the base's file, the keys set, the name and
  // the campaign's search settings, read back by the strict region reader.
  std::map<std::string, int> seen;
  for (const auto& v : variations) {
    toml::table region = toml::parse(base_text, source + " (base region)");
    for (const auto& [key, value] : v.keys) {
      if (const std::string why = SetNumber(&region, key, value); !why.empty())
        throw ConfigError(Where(source, v.where) + "key '" + key + "': " + why);
      if (std::find(c.varied_keys.begin(), c.varied_keys.end(), key) ==
          c.varied_keys.end())
        c.varied_keys.push_back(key);
    }
    const std::string region_name = c.name + "-" + v.suffix;
    if (seen[region_name]++ > 0)
      throw ConfigError(Where(source, v.where) + "two variations are named '" +
                        region_name + "'");
    region.insert_or_assign("name", region_name);
    if (const auto* s = doc["search"].as_table()) {
      if (!region.contains("search"))
        region.insert_or_assign("search", toml::table{});
      for (const auto& [k, value] : *s)
        region["search"].as_table()->insert_or_assign(k, value);
    }
    std::ostringstream out;
    out << toml::toml_formatter(region);
    CampaignRegion r;
    r.name = region_name;
    r.keys = v.keys;
    try {
      r.region = adaptive::ParseRegion(out.str(), region_name);
      adaptive::ValidateRegion(r.region);
    } catch (const ConfigError& e) {
      // The generated text's line and column mean nothing to the user: the
      // variation's own place in the campaign file stands for them.
      std::string why = e.what();
      if (why.rfind(region_name + ":", 0) == 0) {
        const auto cut = why.find(": ", region_name.size());
        if (cut != std::string::npos) why = why.substr(cut + 2);
      }
      throw ConfigError(Where(source, v.where) + "region " + region_name +
                        ": " + why);
    }
    c.regions.push_back(std::move(r));
  }
  return c;
}

Campaign LoadCampaign(const std::string& path) {
  std::ifstream in(path, std::ios::binary);
  if (!in) throw ConfigError(path + ": cannot read the campaign file");
  std::ostringstream text;
  text << in.rdbuf();
  const auto folder = std::filesystem::absolute(path).parent_path().string();
  return ParseCampaign(text.str(), path, folder);
}

namespace {

// The newest Hooke-Jeeves session of each region (sessions come oldest first).
std::map<std::string, database::SessionRecord> LastSessions(
    const database::KnowledgeBase& kb) {
  std::map<std::string, database::SessionRecord> last;
  for (auto& s : kb.ListSessions())
    if (s.learner == "hooke-jeeves") last[s.region] = std::move(s);
  return last;
}

// `last`: LastSessions(kb), read once for a whole campaign.
CampaignOutcome StateOf(
    const database::KnowledgeBase& kb,
    const CampaignRegion& r,
    const std::map<std::string, database::SessionRecord>& last) {
  CampaignOutcome o{r.name, "waiting", 0, 0, ""};
  if (const auto f = kb.CurrentFrame(r.name, std::string("hooke-jeeves"))) {
    o.status = "done";
    o.frame = f->id;
    o.session = f->session_id.value_or(0);
    return o;
  }
  if (const auto it = last.find(r.name); it != last.end()) {
    const database::SessionRecord* s = &it->second;
    o.session = s->id;
    o.message = s->message;
    switch (s->status) {
      case database::SessionStatus::kRunning:
        o.status = "running";
        break;
      case database::SessionStatus::kInterrupted:
        o.status = "interrupted";
        break;
      case database::SessionStatus::kFailed:
        o.status = "failed";
        break;
      case database::SessionStatus::kFinished:
        // Stopped by its budget: a partial frame, not the region's current.
        for (const auto& f : kb.ListFrames(r.name)) {
          if (f.session_id == s->id && f.learner == "hooke-jeeves") {
            o.status = "partial";
            o.frame = f.id;
          }
        }
        break;
    }
  }
  return o;
}

// Learns (or resumes) one region; never throws but Interrupted.
CampaignOutcome LearnOne(database::KnowledgeBase* kb,
                         const CampaignRegion& r,
                         const CampaignOptions& options) {
  CampaignOutcome o = StateOf(*kb, r, LastSessions(*kb));
  if ((o.status == "done" || o.status == "partial") && !options.force) {
    if (o.status == "done") o.status = "skipped";
    return o;
  }
  if (o.status == "running") return o;  // another process has it
  LearnOptions learn;
  learn.search.Apply(r.region.search);
  if (options.strategy) learn.search.strategy = *options.strategy;
  if (options.max_evals) learn.search.max_evaluations = *options.max_evals;
  const bool resume =
      !options.force && (o.status == "interrupted" || o.status == "failed");
  if (resume) learn.resume_session = o.session;
  try {
    LearnResult result;
    try {
      result =
          RunLearningSession(kb, r.region, RegionExperimenter(r.region), learn);
    } catch (const database::DatabaseError& e) {
      // A session that cannot be resumed (its rules changed, say): afresh.
      if (!resume || e.kind() != database::ErrorKind::kBadInput) throw;
      learn.resume_session.reset();
      result =
          RunLearningSession(kb, r.region, RegionExperimenter(r.region), learn);
    }
    o.session = result.session_id;
    o.frame = result.frame_id;
    o.status = result.frame_id == 0 ? "failed"
               : result.summary.termination == SearchTermination::kBudget
                   ? "partial"
               : learn.resume_session ? "resumed"
                                      : "learned";
    o.message = result.summary.message;
  } catch (const Interrupted&) {
    throw;
  } catch (const std::exception& e) {
    o.status = "failed";
    o.message = e.what();
  }
  return o;
}

}  // namespace

void CheckCampaignRegions(const std::string& kb_path, const Campaign& c) {
  auto kb = database::KnowledgeBase::Open(kb_path);
  for (const auto& r : c.regions) {
    const auto existing = kb.FindRegion(r.name);
    if (!existing) continue;
    const auto problem = RegionProblem(r.region);
    if (!database::SameDefinition(existing->definition,
                                  problem.region.definition))
      throw database::DatabaseError(
          database::ErrorKind::kBadInput,
          c.source + ": region '" + r.name + "' is already in " + kb_path +
              " with another definition (" +
              database::DefinitionDifference(existing->definition,
                                             problem.region.definition) +
              "); rename the campaign or its variation");
  }
}

std::vector<CampaignOutcome> CampaignStatus(const std::string& kb_path,
                                            const Campaign& campaign) {
  database::OpenOptions read;
  read.read_only = true;
  std::vector<CampaignOutcome> out;
  if (!database::IsServerAddress(kb_path) &&
      !std::filesystem::exists(kb_path)) {
    for (const auto& r : campaign.regions)
      out.push_back({r.name, "waiting", 0, 0, ""});
    return out;
  }
  auto kb = database::KnowledgeBase::Open(kb_path, read);
  const auto last = LastSessions(kb);
  for (const auto& r : campaign.regions) out.push_back(StateOf(kb, r, last));
  return out;
}

namespace {

std::vector<CampaignOutcome> RunWorker(const std::string& kb_path,
                                       const Campaign& campaign,
                                       const CampaignOptions& options) {
  if (!database::IsServerAddress(kb_path))
    throw database::DatabaseError(
        database::ErrorKind::kBadInput,
        "--worker needs a PostgreSQL knowledge base (--db "
        "postgresql://USER@HOST:PORT/DB); on one machine use --jobs N");
  if (options.force || options.jobs > 1)
    throw database::DatabaseError(
        database::ErrorKind::kBadInput,
        "--worker learns what is not yet learned: not with --force or --jobs");
  CheckCampaignRegions(kb_path, campaign);
  auto kb = database::KnowledgeBase::Open(kb_path);
  std::map<std::string, CampaignOutcome> mine;  // what this worker did
  std::set<std::string> failed_before;
  {
    const auto last = LastSessions(kb);
    for (const auto& r : campaign.regions)
      if (StateOf(kb, r, last).status == "failed") failed_before.insert(r.name);
  }
  // Nothing for this worker to do: learned, stopped by its budget, or failed
  // since the worker started (a failure from before is retried once).
  auto settled = [&failed_before](const CampaignRegion& r,
                                  const std::string& state) {
    return state == "done" || state == "partial" ||
           (state == "failed" && failed_before.count(r.name) == 0);
  };
  for (;;) {
    if (InterruptSignal() != 0) throw Interrupted(InterruptSignal());
    bool progressed = false, others = false;
    const auto last = LastSessions(kb);
    for (const auto& r : campaign.regions) {
      if (settled(r, StateOf(kb, r, last).status)) continue;
      if (mine.count(r.name) != 0) continue;  // this worker tried it already
      if (!kb.TryClaim(r.name)) {
        others = true;
        continue;
      }
      // The list above may be stale: another worker may have finished the
      // region and let it go since. Read its state again under the claim; a
      // region found learned (or stopped by its budget) is not this worker's
      // outcome, and the list is read afresh.
      if (settled(r, StateOf(kb, r, LastSessions(kb)).status)) {
        kb.ReleaseClaim(r.name);
        progressed = true;
        break;
      }
      CampaignOutcome o;
      try {
        o = LearnOne(&kb, r, options);  // reads the region's state again
      } catch (...) {
        try {
          kb.ReleaseClaim(r.name);
        } catch (const std::exception&) {
          // The connection is gone, and the claim with it.
        }
        throw;
      }
      // A region that failed because the server went away: this worker stops
      // (exit 1, the reason said) instead of failing every region after it.
      if (o.status == "failed") kb.CheckReachable();
      kb.ReleaseClaim(r.name);
      if (o.status == "running") {  // a session outside the campaign's workers
        others = true;
        continue;
      }
      if (o.status != "skipped") {
        if (options.progress) options.progress(o);
        mine[r.name] = o;
      }
      progressed = true;
      break;  // the knowledge base has moved on: look again from the start
    }
    if (progressed) continue;
    if (!others) break;
    // Regions held by other workers: wait, to take over any whose worker dies.
    for (int i = 0; i < 2 && InterruptSignal() == 0; ++i)
      std::this_thread::sleep_for(std::chrono::milliseconds(100));
  }
  std::vector<CampaignOutcome> out = CampaignStatus(kb_path, campaign);
  for (auto& o : out) {
    if (const auto it = mine.find(o.region); it != mine.end()) {
      o = it->second;
    } else if (o.status == "done") {
      o.status = "skipped";
      o.message = "learned by another worker or before";
    }
  }
  return out;
}

}  // namespace

std::vector<CampaignOutcome> RunCampaign(const std::string& kb_path,
                                         const Campaign& campaign,
                                         const CampaignOptions& options) {
  if (options.worker) return RunWorker(kb_path, campaign, options);
  CheckCampaignRegions(kb_path, campaign);
  const int n = static_cast<int>(campaign.regions.size());
  const std::vector<CampaignOutcome> before = CampaignStatus(kb_path, campaign);
  const int jobs = std::clamp(options.jobs, 1, std::max(1, n));
  if (jobs == 1) {
    auto kb = database::KnowledgeBase::Open(kb_path);
    std::vector<CampaignOutcome> out;
    for (const auto& r : campaign.regions) {
      out.push_back(LearnOne(&kb, r, options));
      if (options.progress) options.progress(out.back());
    }
    return out;
  }
  // Workers take the next region from a counter in shared memory as they
  // become free; each opens its own connection (none is open across fork).
  void* shared = mmap(nullptr, sizeof(std::atomic<int>), PROT_READ | PROT_WRITE,
                      MAP_SHARED | MAP_ANONYMOUS, -1, 0);
  if (shared == MAP_FAILED)
    throw std::runtime_error("campaign: cannot share the work queue (mmap)");
  auto* next = new (shared) std::atomic<int>(0);
  std::fflush(nullptr);
  std::vector<pid_t> workers;
  for (int w = 0; w < jobs; ++w) {
    const pid_t pid = fork();
    if (pid < 0) break;
    if (pid == 0) {
      int code = 0;
      try {
        auto kb = database::KnowledgeBase::Open(kb_path);
        for (int i; (i = next->fetch_add(1)) < n;) {
          const auto o =
              LearnOne(&kb, campaign.regions[static_cast<size_t>(i)], options);
          if (options.progress) options.progress(o);
          if (o.status == "failed") code = 1;
        }
      } catch (const Interrupted& e) {
        std::fflush(nullptr);
        _exit(e.exit_status());
      } catch (const std::exception& e) {
        std::fprintf(stderr, "campaign worker: %s\n", e.what());
        code = 1;
      }
      std::fflush(nullptr);
      _exit(code);
    }
    workers.push_back(pid);
  }
  int interrupted = 0;
  for (pid_t pid : workers) {
    int status = 0;
    while (waitpid(pid, &status, 0) < 0 && errno == EINTR) {
    }
    if (WIFEXITED(status) && WEXITSTATUS(status) > 128)
      interrupted = WEXITSTATUS(status) - 128;
    if (WIFSIGNALED(status) &&
        (WTERMSIG(status) == SIGINT || WTERMSIG(status) == SIGTERM))
      interrupted = WTERMSIG(status);
  }
  munmap(shared, sizeof(std::atomic<int>));
  if (workers.empty())
    throw std::runtime_error("campaign: cannot start a worker (fork)");
  if (interrupted != 0 || InterruptSignal() != 0)
    throw Interrupted(interrupted != 0 ? interrupted : InterruptSignal());
  // What the workers did, as the knowledge base now has it.
  std::vector<CampaignOutcome> out = CampaignStatus(kb_path, campaign);
  for (size_t i = 0; i < out.size(); ++i) {
    auto& o = out[i];
    const std::string& was = before[i].status;
    if (o.status == "done") {
      const bool relearned = options.force || was != "done";
      o.status = !relearned ? "skipped"
                 : (was == "interrupted" || was == "failed") && !options.force
                     ? "resumed"
                     : "learned";
    } else if (was == "running" && o.status == "running") {
      o.message = "running in another process";
    } else if (o.status == "waiting") {
      o.status = "failed";  // a worker gave up on it (its message on stderr)
    }
    // "partial": stopped by its budget (now or before), its frame not current.
  }
  return out;
}

}  // namespace adaptune::engine
