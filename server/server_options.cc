#include "server/server_options.h"

#include <cmath>
#include <fstream>
#include <sstream>

#include <fmt/format.h>
#include <yaml-cpp/yaml.h>

#include "server/store/open_store.h"

namespace ferret::server {
namespace {

absl::Status Bad(const std::string& m) { return absl::InvalidArgumentError(m); }

absl::StatusOr<Role> ParseRole(const std::string& s) {
  if (s == "robot") return Role::kRobot;
  if (s == "operator") return Role::kOperator;
  return Bad(fmt::format("token role '{}', must be robot or operator", s));
}

}  // namespace

bool IsLoopbackAddress(const std::string& host_port) {
  const std::string host = host_port.substr(0, host_port.rfind(':'));
  return host == "127.0.0.1" || host == "localhost" || host == "[::1]" || host == "::1";
}

bool ServerOptions::listens_on_loopback() const { return IsLoopbackAddress(listen); }

absl::Status ServerOptions::Validate() const {
  const auto colon = listen.rfind(':');
  if (colon == std::string::npos || colon + 1 == listen.size()) {
    return Bad(fmt::format("listen = '{}', must be HOST:PORT", listen));
  }
  if (!metrics_listen.empty()) {
    const auto mc = metrics_listen.rfind(':');
    if (mc == std::string::npos || mc == 0 || mc + 1 == metrics_listen.size() ||
        metrics_listen.find_first_not_of("0123456789", mc + 1) != std::string::npos) {
      return Bad(fmt::format("metrics_listen = '{}', must be HOST:PORT", metrics_listen));
    }
    if (metrics_listen == listen && metrics_listen.substr(mc + 1) != "0") {
      return Bad(fmt::format("metrics_listen = '{}' is the gRPC address too", metrics_listen));
    }
    if (!IsLoopbackAddress(metrics_listen) && tokens.empty() && !allow_insecure_remote) {
      return Bad(fmt::format(
          "metrics_listen = '{}' is not loopback and no tokens are configured: anyone could "
          "read every session's metrics; configure tokens (scrapes then authenticate as an "
          "operator), or pass --allow-insecure-remote to do it anyway",
          metrics_listen));
    }
  }
  if (store.empty()) return Bad("store must name a SQLite file or a postgresql:// URI");
  if (!replica_id.empty() && !IsPostgresStore(store)) {
    return Bad(
        fmt::format("replica_id = '{}' needs a shared store (a postgresql:// URI), not "
                    "the SQLite file '{}'",
                    replica_id, store));
  }
  if (replica_id.size() > 128 ||
      replica_id.find_first_not_of("abcdefghijklmnopqrstuvwxyzABCDEFGHIJKLMNOPQRSTUVWXYZ"
                                   "0123456789._-") != std::string::npos) {
    return Bad(
        fmt::format("replica_id = '{}': at most 128 of [A-Za-z0-9._-]", replica_id.substr(0, 140)));
  }
  if (!(lease_seconds > 0.0 && lease_seconds <= 3600.0)) {
    return Bad(fmt::format("lease_seconds = {}, must be in (0, 3600]", lease_seconds));
  }
  if (workers < 0 || workers > 1024) {
    return Bad(fmt::format("workers = {}, must be in [0, 1024] (0 = one per core)", workers));
  }
  if (max_watches_per_principal < 1) {
    return Bad(
        fmt::format("max_watches_per_principal = {}, must be >= 1", max_watches_per_principal));
  }
  if (max_rpc_threads < 16) {
    return Bad(fmt::format("max_rpc_threads = {}, must be >= 16", max_rpc_threads));
  }
  if (perception_threads < 0 || perception_threads > 64) {
    return Bad(
        fmt::format("perception_threads = {}, must be in [0, 64] (0: one per planning worker)",
                    perception_threads));
  }
  if (planning_nice < 0 || planning_nice > 19) {
    return Bad(fmt::format("planning_nice = {}, must be in [0, 19]", planning_nice));
  }
  if (max_queued_steps < 1) {
    return Bad(fmt::format("max_queued_steps = {}, must be >= 1", max_queued_steps));
  }
  if (limits.max_sessions < 1) {
    return Bad(fmt::format("max_sessions = {}, must be >= 1", limits.max_sessions));
  }
  if (limits.max_threads_per_session < 1) {
    return Bad(
        fmt::format("max_threads_per_session = {}, must be >= 1", limits.max_threads_per_session));
  }
  if (limits.max_history_bytes < (std::uint64_t{1} << 20)) {
    return Bad(fmt::format("max_history_bytes = {}, must be >= 1 MiB", limits.max_history_bytes));
  }
  if (limits.restore_threads < 0 || limits.restore_threads > 256) {
    return Bad(fmt::format("restore_threads = {}, must be in [0, 256] (0: one per core)",
                           limits.restore_threads));
  }
  if (!(limits.restore_limit_seconds >= 0.0) || !std::isfinite(limits.restore_limit_seconds)) {
    return Bad(fmt::format("restore_limit_seconds = {}, must be finite and >= 0 (0: no limit)",
                           limits.restore_limit_seconds));
  }
  if (absl::Status s = limits.input.Validate(); !s.ok()) return s;
  if (!(limits.evict_closed_after_seconds >= 0.0)) {
    return Bad(fmt::format("evict_closed_after_seconds = {}, must be >= 0",
                           limits.evict_closed_after_seconds));
  }
  for (const auto& [token, entry] : tokens) {
    // An empty name would own sessions as "" (what callers are without auth).
    if (entry.name.empty()) return Bad("tokens: a token has an empty principal name");
    if (token.empty())
      return Bad(fmt::format("tokens: principal '{}' has an empty token", entry.name));
  }
  if (limits.max_node_budget < 1000) {
    return Bad(fmt::format("max_node_budget = {}, must be >= 1000", limits.max_node_budget));
  }
  if (max_message_bytes < (1 << 20)) {
    return Bad(fmt::format("max_message_bytes = {}, must be >= 1 MiB", max_message_bytes));
  }
  if (!(deadline_margin >= 0.0 && deadline_margin < 10.0)) {
    return Bad(fmt::format("deadline_margin = {}, must be in [0, 10) seconds", deadline_margin));
  }
  if (!(redo_limit_seconds >= 0.0 && redo_limit_seconds <= 600.0)) {
    return Bad(fmt::format("redo_limit_seconds = {}, must be in [0, 600]", redo_limit_seconds));
  }
  if (!(commit_lead_seconds >= 0.0 && commit_lead_seconds <= 1.0)) {
    return Bad(fmt::format("commit_lead_seconds = {}, must be in [0, 1]", commit_lead_seconds));
  }
  if (!(gone_client_grace_seconds >= 0.0 && gone_client_grace_seconds <= 60.0)) {
    return Bad(fmt::format("gone_client_grace_seconds = {}, must be in [0, 60]",
                           gone_client_grace_seconds));
  }
  if (!(drain_seconds >= 0.0 && drain_seconds <= 600.0)) {
    return Bad(fmt::format("drain_seconds = {}, must be in [0, 600]", drain_seconds));
  }
  if (tls_cert.empty() != tls_key.empty()) {
    return Bad("tls_cert and tls_key go together");
  }
  if (!tls_client_ca.empty() && tls_cert.empty()) {
    return Bad("tls_client_ca (mutual TLS) needs tls_cert and tls_key");
  }
  for (const std::string* f : {&tls_cert, &tls_key, &tls_client_ca}) {
    if (!f->empty() && !std::ifstream(*f)) return Bad(fmt::format("cannot read '{}'", *f));
  }
  if (!semantic.model_path.empty()) {
    if (semantic.class_names.empty()) {
      return Bad("semantic.model needs its class names (semantic.classes or classes_file)");
    }
    if (absl::Status s = semantic.Validate(); !s.ok()) {
      return Bad(fmt::format("semantic: {}", std::string(s.message())));
    }
  } else if (!semantic.class_names.empty()) {
    return Bad("semantic class names without semantic.model");
  }
  static const char* kLevels[] = {"trace", "debug", "info", "warn", "error"};
  if (std::find(std::begin(kLevels), std::end(kLevels), log_level) == std::end(kLevels)) {
    return Bad(
        fmt::format("log_level = '{}', must be trace, debug, info, warn or error", log_level));
  }
  // TLS alone encrypts but does not tell callers apart: without tokens every caller is the
  // anonymous operator, who may steer every session.
  if (!listens_on_loopback() && tokens.empty() && !allow_insecure_remote) {
    return Bad(fmt::format(
        "listen = '{}' is not loopback and no tokens are configured{}: every caller would be "
        "an operator; configure tokens, or pass --allow-insecure-remote to do it anyway",
        listen, tls_cert.empty() ? "" : " (TLS alone does not authenticate callers)"));
  }
  return absl::OkStatus();
}

namespace {

// An InputLimits key of the config file (the field's name): read into `limits`, true; any other
// key: false. Throws YAML::Exception for a value of the wrong type.
bool ReadInputLimit(const std::string& key, const YAML::Node& v, InputLimits* limits) {
  const std::pair<const char*, int*> ints[] = {
      {"max_labels", &limits->max_labels},
      {"max_target_images", &limits->max_target_images},
      {"max_tree_depth", &limits->max_tree_depth},
      {"max_rollout_steps", &limits->max_rollout_steps},
      {"max_session_steps", &limits->max_session_steps},
      {"max_observation_objects", &limits->max_observation_objects},
      {"max_image_side", &limits->max_image_side}};
  for (const auto& [name, field] : ints) {
    if (key == name) {
      *field = v.as<int>();
      return true;
    }
  }
  const std::pair<const char*, std::size_t*> sizes[] = {
      {"max_label_bytes", &limits->max_label_bytes},
      {"max_target_image_bytes", &limits->max_target_image_bytes},
      {"max_cloud_points", &limits->max_cloud_points}};
  for (const auto& [name, field] : sizes) {
    if (key == name) {
      *field = v.as<std::size_t>();
      return true;
    }
  }
  if (key == "max_budget_seconds") {
    limits->max_budget_seconds = v.as<double>();
    return true;
  }
  if (key == "max_budget_simulations") {
    limits->max_budget_simulations = v.as<std::uint64_t>();
    return true;
  }
  return false;
}

}  // namespace

absl::StatusOr<ServerOptions> LoadServerConfig(const std::string& path, ServerOptions o) {
  YAML::Node root;
  try {
    root = YAML::LoadFile(path);
  } catch (const YAML::Exception& e) {
    return Bad(fmt::format("config '{}': {}", path, e.what()));
  }
  if (!root.IsMap()) return Bad(fmt::format("config '{}': the top level must be a map", path));
  try {
    for (const auto& kv : root) {
      const std::string key = kv.first.as<std::string>();
      const YAML::Node& v = kv.second;
      if (ReadInputLimit(key, v, &o.limits.input)) continue;
      if (key == "listen")
        o.listen = v.as<std::string>();
      else if (key == "store")
        o.store = v.as<std::string>();
      else if (key == "replica_id")
        o.replica_id = v.as<std::string>();
      else if (key == "lease_seconds")
        o.lease_seconds = v.as<double>();
      else if (key == "workers")
        o.workers = v.as<int>();
      else if (key == "perception_threads")
        o.perception_threads = v.as<int>();
      else if (key == "max_queued_steps")
        o.max_queued_steps = v.as<int>();
      else if (key == "planning_nice")
        o.planning_nice = v.as<int>();
      else if (key == "max_watches_per_principal")
        o.max_watches_per_principal = v.as<int>();
      else if (key == "max_rpc_threads")
        o.max_rpc_threads = v.as<int>();
      else if (key == "max_sessions")
        o.limits.max_sessions = v.as<int>();
      else if (key == "max_node_budget")
        o.limits.max_node_budget = v.as<std::uint64_t>();
      else if (key == "max_threads_per_session")
        o.limits.max_threads_per_session = v.as<int>();
      else if (key == "max_particles")
        o.limits.max_particles = v.as<std::uint32_t>();
      else if (key == "max_history_bytes")
        o.limits.max_history_bytes = v.as<std::uint64_t>();
      else if (key == "restore_limit_seconds")
        o.limits.restore_limit_seconds = v.as<double>();
      else if (key == "restore_threads")
        o.limits.restore_threads = v.as<int>();
      else if (key == "evict_closed_after_seconds")
        o.limits.evict_closed_after_seconds = v.as<double>();
      else if (key == "max_message_bytes")
        o.max_message_bytes = v.as<int>();
      else if (key == "deadline_margin")
        o.deadline_margin = v.as<double>();
      else if (key == "drain_seconds")
        o.drain_seconds = v.as<double>();
      else if (key == "redo_limit_seconds")
        o.redo_limit_seconds = v.as<double>();
      else if (key == "commit_lead_seconds")
        o.commit_lead_seconds = v.as<double>();
      else if (key == "gone_client_grace_seconds")
        o.gone_client_grace_seconds = v.as<double>();
      else if (key == "tls_cert")
        o.tls_cert = v.as<std::string>();
      else if (key == "tls_key")
        o.tls_key = v.as<std::string>();
      else if (key == "tls_client_ca")
        o.tls_client_ca = v.as<std::string>();
      else if (key == "metrics_listen")
        o.metrics_listen = v.as<std::string>();
      else if (key == "allow_insecure_remote")
        o.allow_insecure_remote = v.as<bool>();
      else if (key == "log_level")
        o.log_level = v.as<std::string>();
      else if (key == "log_json")
        o.log_json = v.as<bool>();
      else if (key == "semantic") {
        if (!v.IsMap()) return Bad(fmt::format("config '{}': semantic must be a map", path));
        for (const auto& field : v) {
          const std::string name = field.first.as<std::string>();
          const YAML::Node& f = field.second;
          if (name == "model") {
            o.semantic.model_path = f.as<std::string>();
          } else if (name == "classes") {
            o.semantic.class_names = f.as<std::vector<std::string>>();
          } else if (name == "classes_file") {
            if (absl::Status s = LoadClassNames(f.as<std::string>(), &o.semantic.class_names);
                !s.ok()) {
              return s;
            }
          } else if (name == "input_size") {
            o.semantic.input_size = f.as<int>();
          } else if (name == "confidence") {
            o.semantic.confidence = f.as<double>();
          } else if (name == "nms_iou") {
            o.semantic.nms_iou = f.as<double>();
          } else {
            return Bad(fmt::format("config '{}': unknown key 'semantic.{}'", path, name));
          }
        }
      } else if (key == "tokens") {
        for (const auto& t : v) {
          auto role = ParseRole(t["role"].as<std::string>("robot"));
          if (!role.ok()) return role.status();
          const std::string token = t["token"].as<std::string>();
          if (token.empty()) return Bad("config: tokens[].token must not be empty");
          o.tokens[token] = {t["name"].as<std::string>(), *role};
        }
      } else {
        return Bad(fmt::format("config '{}': unknown key '{}'", path, key));
      }
    }
  } catch (const YAML::Exception& e) {
    return Bad(fmt::format("config '{}': {}", path, e.what()));
  }
  return o;
}

absl::Status LoadTokenFile(const std::string& path, std::map<std::string, TokenEntry>* tokens) {
  std::ifstream in(path);
  if (!in) return Bad(fmt::format("cannot read token file '{}'", path));
  std::string line;
  int n = 0;
  while (std::getline(in, line)) {
    ++n;
    if (line.empty() || line[0] == '#') continue;
    std::istringstream fields(line);
    std::string role, name, token, extra;
    fields >> role >> name >> token;
    if (token.empty() || (fields >> extra)) {
      return Bad(fmt::format("{}:{}: expected 'role name token'", path, n));
    }
    auto r = ParseRole(role);
    if (!r.ok()) return Bad(fmt::format("{}:{}: {}", path, n, std::string(r.status().message())));
    (*tokens)[token] = {name, *r};
  }
  return absl::OkStatus();
}

absl::Status LoadClassNames(const std::string& path, std::vector<std::string>* names) {
  std::ifstream in(path);
  if (!in) return Bad(fmt::format("cannot read class names file '{}'", path));
  names->clear();
  std::string line;
  while (std::getline(in, line)) {
    while (!line.empty() && (line.back() == '\r' || line.back() == ' ')) line.pop_back();
    if (!line.empty()) names->push_back(line);
  }
  if (names->empty()) return Bad(fmt::format("class names file '{}' is empty", path));
  return absl::OkStatus();
}

absl::Status CheckSemanticModel(const perception::YoloOptions& semantic) {
  if (semantic.model_path.empty()) return absl::OkStatus();
  auto detector = perception::YoloDetector::Create(semantic);
  if (!detector.ok()) {
    return Bad(fmt::format("semantic model: {}", std::string(detector.status().message())));
  }
  perception::Image blank;
  blank.width = 64;
  blank.height = 48;
  blank.bgr.assign(std::size_t{64} * 48 * 3, 0);
  if (auto hits = (*detector)->Detect(blank); !hits.ok()) {
    return Bad(fmt::format("semantic model '{}': {}", semantic.model_path,
                           std::string(hits.status().message())));
  }
  return absl::OkStatus();
}

}  // namespace ferret::server
