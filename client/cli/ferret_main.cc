// ferret: the operator CLI. kubectl/grpcurl-style subcommands over the ferret.v1 API:
//   ferret sessions [-o table|wide|json] [--all]     ferret show ID [-o json]
//   ferret watch ID                                  ferret belief ID [--png FILE]
//   ferret pause|resume|close ID                     ferret override ID KIND [INDEX|OBJECT]
//   ferret health                                    ferret stats [-o json]
// Exit codes: 0 ok, 1 other error, 2 usage, 3 server unreachable, 4 unknown session,
// 5 not allowed (token missing, wrong or not permitted), 6 refused (bad argument or state).
// `health` follows grpc_health_probe: 0 serving, 2 connection failure, 3 RPC failure,
// 4 not serving.
#include <unistd.h>

#include <chrono>
#include <cstdio>
#include <deque>
#include <fstream>
#include <functional>
#include <string>

#include <fmt/format.h>
#include <google/protobuf/util/json_util.h>
#include <CLI/CLI.hpp>

#include "client/cli/belief_map.h"
#include "client/cli/render.h"
#include "client/connection.h"
#include "ferret/v1/service.grpc.pb.h"
#include "grpc/health/v1/health.grpc.pb.h"

namespace {

using namespace ferret;  // NOLINT(google-build-using-namespace): a main file

double Now() {
  return std::chrono::duration<double>(std::chrono::system_clock::now().time_since_epoch()).count();
}

std::string Json(const google::protobuf::Message& m) {
  std::string out;
  google::protobuf::util::JsonPrintOptions o;
  o.add_whitespace = true;
  o.preserve_proto_field_names = true;
  (void)google::protobuf::util::MessageToJsonString(m, &out, o);
  return out;
}

int ExitCode(const grpc::Status& s) {
  switch (s.error_code()) {
    case grpc::StatusCode::OK:
      return 0;
    case grpc::StatusCode::UNAVAILABLE:
    case grpc::StatusCode::DEADLINE_EXCEEDED:
      return 3;
    case grpc::StatusCode::NOT_FOUND:
      return 4;
    case grpc::StatusCode::UNAUTHENTICATED:
    case grpc::StatusCode::PERMISSION_DENIED:
      return 5;
    case grpc::StatusCode::INVALID_ARGUMENT:
    case grpc::StatusCode::FAILED_PRECONDITION:
    case grpc::StatusCode::ALREADY_EXISTS:
    case grpc::StatusCode::RESOURCE_EXHAUSTED:
      return 6;
    default:
      return 1;
  }
}

int Report(const grpc::Status& s, const std::string& server) {
  if (s.ok()) return 0;
  std::string hint;
  if (s.error_code() == grpc::StatusCode::UNAVAILABLE ||
      s.error_code() == grpc::StatusCode::DEADLINE_EXCEEDED) {
    hint = fmt::format(" (is ferretd running at {}? set --server or FERRET_SERVER)", server);
  } else if (s.error_code() == grpc::StatusCode::UNAUTHENTICATED) {
    hint = " (set --token or FERRET_TOKEN)";
  }
  std::fprintf(stderr, "ferret: %s%s\n", s.error_message().c_str(), hint.c_str());
  return ExitCode(s);
}

struct Context {
  client::ConnectionOptions connection;
  double timeout = 10.0;
  std::shared_ptr<grpc::Channel> channel;
  std::unique_ptr<v1::Ferret::Stub> stub;

  // `session`: the id the call is about (the replicas' proxy routes by it).
  void Prepare(grpc::ClientContext* ctx, bool deadline = true,
               const std::string& session = "") const {
    client::Authorize(connection, ctx);
    client::RouteTo(session, ctx);
    if (deadline) {
      ctx->set_deadline(std::chrono::system_clock::now() +
                        std::chrono::milliseconds(static_cast<int>(timeout * 1000)));
    }
  }
};

int Sessions(Context& c, const std::string& output, bool all) {
  std::vector<v1::Session> sessions;
  v1::ListSessionsRequest request;
  request.set_include_closed(all);
  request.set_page_size(500);
  while (true) {
    grpc::ClientContext ctx;
    c.Prepare(&ctx);
    v1::ListSessionsResponse page;
    if (grpc::Status s = c.stub->ListSessions(&ctx, request, &page); !s.ok()) {
      return Report(s, c.connection.server);
    }
    sessions.insert(sessions.end(), page.sessions().begin(), page.sessions().end());
    if (page.next_page_token().empty()) break;
    request.set_page_token(page.next_page_token());
  }
  if (output == "json") {
    v1::ListSessionsResponse all_pages;
    for (const auto& s : sessions) *all_pages.add_sessions() = s;
    std::printf("%s\n", Json(all_pages).c_str());
  } else if (sessions.empty()) {
    std::printf("no sessions%s\n", all ? "" : " (closed ones are listed with --all)");
  } else {
    std::printf("%s", client::cli::SessionTable(sessions, output == "wide", Now()).c_str());
  }
  return 0;
}

int Show(Context& c, const std::string& id, const std::string& output) {
  grpc::ClientContext ctx;
  c.Prepare(&ctx, true, id);
  v1::GetSessionRequest request;
  request.set_session_id(id);
  v1::Session s;
  if (grpc::Status st = c.stub->GetSession(&ctx, request, &s); !st.ok()) {
    return Report(st, c.connection.server);
  }
  std::printf("%s", output == "json" ? (Json(s) + "\n").c_str()
                                     : client::cli::SessionDetails(s, Now()).c_str());
  return 0;
}

int Watch(Context& c, const std::string& id) {
  grpc::ClientContext ctx;
  c.Prepare(&ctx, false, id);
  v1::WatchSessionRequest request;
  request.set_session_id(id);
  auto reader = c.stub->WatchSession(&ctx, request);
  const bool tty = isatty(STDOUT_FILENO) != 0;
  std::deque<v1::SessionEvent> steps;
  v1::SessionEvent e;
  v1::Session session;
  std::string map;  // the belief map under the steps, redrawn when the belief changes
  while (reader->Read(&e)) {
    session = e.session();
    const bool stepped = e.kind() == v1::SessionEvent::KIND_STEP;
    if (stepped || (e.kind() == v1::SessionEvent::KIND_SNAPSHOT && e.has_step())) {
      steps.push_back(e);
      if (steps.size() > 12) steps.pop_front();  // with the map, a 45-row terminal holds it
    }
    std::string screen = client::cli::WatchScreen(
        session, std::vector<v1::SessionEvent>(steps.begin(), steps.end()), Now());
    if (tty) {
      // The belief map as `ferret belief` draws it (its PNG is the picture): fetched for the
      // first screen and after each step, kept when the session has closed (its belief is gone).
      if (stepped || e.kind() == v1::SessionEvent::KIND_SNAPSHOT) {
        grpc::ClientContext belief_ctx;
        c.Prepare(&belief_ctx, true, id);
        v1::GetBeliefRequest get;
        get.set_session_id(id);
        v1::Belief belief;
        if (c.stub->GetBelief(&belief_ctx, get, &belief).ok()) {
          client::cli::BeliefMapOptions options;
          options.max_cols = 72;
          options.max_rows = 14;
          options.compact = true;
          map = client::cli::BeliefMap(belief, session.config().workspace(), session.last_action(),
                                       options);
        }
      }
      if (!map.empty()) screen += "\n" + map;
      std::printf("\033[H\033[2J%s", screen.c_str());  // home, clear, redraw
    } else if (e.kind() == v1::SessionEvent::KIND_STEP) {
      std::printf("step %llu: %s\n", static_cast<unsigned long long>(e.step().sequence()),
                  client::cli::DescribeAction(e.step().action()).c_str());
    } else {
      std::printf("session %s: %s\n", session.id().c_str(),
                  client::cli::StateName(session.state()).c_str());
    }
    std::fflush(stdout);
  }
  return Report(reader->Finish(), c.connection.server);
}

int Belief(Context& c, const std::string& id, const std::string& png, int width) {
  grpc::ClientContext ctx;
  c.Prepare(&ctx, true, id);
  v1::GetBeliefRequest request;
  request.set_session_id(id);
  request.set_include_png(!png.empty());
  request.set_png_scale(8);
  v1::Belief b;
  if (grpc::Status s = c.stub->GetBelief(&ctx, request, &b); !s.ok()) {
    return Report(s, c.connection.server);
  }
  if (!png.empty()) {
    std::ofstream out(png, std::ios::binary);
    out << b.grid().png();
    if (!out) {
      std::fprintf(stderr, "ferret: cannot write %s\n", png.c_str());
      return 1;
    }
    std::printf("belief of %s (after sequence %llu) written to %s\n", id.c_str(),
                static_cast<unsigned long long>(b.sequence()), png.c_str());
    return 0;
  }
  // The map needs the workspace and the last action: the session's.
  grpc::ClientContext session_ctx;
  c.Prepare(&session_ctx, true, id);
  v1::GetSessionRequest get;
  get.set_session_id(id);
  v1::Session session;
  if (grpc::Status s = c.stub->GetSession(&session_ctx, get, &session); !s.ok()) {
    return Report(s, c.connection.server);
  }
  const bool colour = isatty(STDOUT_FILENO) != 0 && std::getenv("NO_COLOR") == nullptr;
  client::cli::BeliefMapOptions map;
  map.max_cols = width;
  map.colour = colour;
  std::printf(
      "%s",
      client::cli::BeliefMap(b, session.config().workspace(), session.last_action(), map).c_str());
  return 0;
}

template <typename Request, typename Method>
int Control(Context& c, const std::string& id, Method method, const char* verb) {
  grpc::ClientContext ctx;
  c.Prepare(&ctx, true, id);
  Request request;
  request.set_session_id(id);
  v1::Session s;
  if (grpc::Status st = ((*c.stub).*method)(&ctx, request, &s); !st.ok()) {
    return Report(st, c.connection.server);
  }
  std::printf("session %s %s: %s\n", id.c_str(), verb, client::cli::StateName(s.state()).c_str());
  return 0;
}

int Override(Context& c, const std::string& id, const std::string& kind, std::uint64_t arg) {
  v1::OverrideNextActionRequest request;
  request.set_session_id(id);
  v1::Action* a = request.mutable_action();
  if (kind == "move_base") {
    a->mutable_move_base()->set_index(static_cast<std::uint32_t>(arg));
  } else if (kind == "move_head") {
    a->mutable_move_head()->set_index(static_cast<std::uint32_t>(arg));
  } else if (kind == "move_lift") {
    a->mutable_move_lift()->set_index(static_cast<std::uint32_t>(arg));
  } else if (kind == "remove") {
    a->mutable_remove_object()->set_object_id(arg);
  } else if (kind == "declare") {
    a->mutable_declare_target()->set_object_id(arg);
  } else {
    std::fprintf(stderr,
                 "ferret: unknown action '%s': use move_base N, move_head N, move_lift "
                 "N, remove OBJECT or declare OBJECT (0 = the unseen guess)\n",
                 kind.c_str());
    return 2;
  }
  grpc::ClientContext ctx;
  c.Prepare(&ctx, true, id);
  v1::Session s;
  if (grpc::Status st = c.stub->OverrideNextAction(&ctx, request, &s); !st.ok()) {
    return Report(st, c.connection.server);
  }
  std::printf("session %s: the next step returns %s %llu\n", id.c_str(), kind.c_str(),
              static_cast<unsigned long long>(arg));
  return 0;
}

int Health(Context& c) {
  auto stub = grpc::health::v1::Health::NewStub(c.channel);
  grpc::ClientContext ctx;
  c.Prepare(&ctx);
  grpc::health::v1::HealthCheckResponse response;
  const grpc::Status s = stub->Check(&ctx, {}, &response);
  if (!s.ok()) {
    std::fprintf(stderr, "ferret: health check of %s failed: %s\n", c.connection.server.c_str(),
                 s.error_message().c_str());
    return s.error_code() == grpc::StatusCode::UNAVAILABLE ||
                   s.error_code() == grpc::StatusCode::DEADLINE_EXCEEDED
               ? 2
               : 3;
  }
  const bool serving = response.status() == grpc::health::v1::HealthCheckResponse::SERVING;
  std::printf("%s: %s\n", c.connection.server.c_str(),
              grpc::health::v1::HealthCheckResponse::ServingStatus_Name(response.status()).c_str());
  return serving ? 0 : 4;
}

int Stats(Context& c, const std::string& output) {
  grpc::ClientContext ctx;
  c.Prepare(&ctx);
  v1::ServerStats s;
  if (grpc::Status st = c.stub->GetServerStats(&ctx, {}, &s); !st.ok()) {
    return Report(st, c.connection.server);
  }
  if (output == "json") {
    std::printf("%s\n", Json(s).c_str());
    return 0;
  }
  std::printf("ferretd %s, up %.0f s, %u open sessions, RSS %.0f MB\n", s.version().c_str(),
              s.uptime_seconds(), s.open_sessions(),
              static_cast<double>(s.resident_bytes()) / 1048576.0);
  std::printf("planning: %u workers, %u in flight, %u queued\n", s.planning_workers(),
              s.planning_in_flight(), s.planning_queued());
  auto line = [](const std::string& name, const v1::LatencyStats& l) {
    std::printf("%-20s %8llu %7llu %9.2f %9.2f %9.2f %9.2f\n", name.c_str(),
                static_cast<unsigned long long>(l.count()),
                static_cast<unsigned long long>(l.errors()), 1e3 * l.p50_seconds(),
                1e3 * l.p90_seconds(), 1e3 * l.p99_seconds(), 1e3 * l.max_seconds());
  };
  std::printf("%-20s %8s %7s %9s %9s %9s %9s\n", "", "COUNT", "ERRORS", "P50 MS", "P90 MS",
              "P99 MS", "MAX MS");
  line("planning", s.planning());
  line("queue wait", s.queue_wait());
  if (s.perception().count() > 0) line("perception", s.perception());
  std::map<std::string, v1::LatencyStats> rpcs(s.rpc().begin(), s.rpc().end());
  for (const auto& [name, l] : rpcs) line(name, l);
  return 0;
}

}  // namespace

int main(int argc, char** argv) {
  Context c;
  c.connection = client::ConnectionOptions::FromEnvironment();
  CLI::App app{"ferret: watch and steer the sessions of a ferretd"};
  app.footer(
      "Exit codes: 0 ok, 1 error, 2 usage, 3 server unreachable, 4 unknown session, 5 not "
      "allowed, 6 refused. `health`: 0 serving, 2 connection failure, 3 RPC failure, 4 not "
      "serving.");
  app.require_subcommand(1);
  app.add_option("--server", c.connection.server, "ferretd HOST:PORT (env FERRET_SERVER)");
  app.add_option("--token", c.connection.token, "bearer token (env FERRET_TOKEN)");
  app.add_option("--tls-ca", c.connection.tls_ca,
                 "CA of the server certificate (env FERRET_TLS_CA)");
  app.add_option("--timeout", c.timeout, "seconds per call (not for watch)");

  std::string id, output = "table", png, kind;
  bool all = false;
  int width = 80;
  std::uint64_t arg = 0;
  auto* sessions = app.add_subcommand("sessions", "list sessions");
  sessions->add_option("-o,--output", output, "table | wide | json")
      ->check(CLI::IsMember({"table", "wide", "json"}));
  sessions->add_flag("-a,--all", all, "include closed sessions");
  auto* show = app.add_subcommand("show", "one session in detail");
  show->add_option("id", id, "session id")->required();
  show->add_option("-o,--output", output, "text | json");
  auto* watch = app.add_subcommand("watch", "follow a session live until it ends");
  watch->add_option("id", id, "session id")->required();
  auto* belief = app.add_subcommand("belief", "the grid-world belief as a heat map");
  belief->add_option("id", id, "session id")->required();
  belief->add_option("--png", png, "write a PNG instead");
  belief->add_option("--width", width, "terminal columns for the map");
  auto* pause = app.add_subcommand("pause", "steps are refused until resumed");
  pause->add_option("id", id, "session id")->required();
  auto* resume = app.add_subcommand("resume", "accept steps again");
  resume->add_option("id", id, "session id")->required();
  auto* close = app.add_subcommand("close", "end a session (its step log is kept)");
  close->add_option("id", id, "session id")->required();
  auto* override_cmd = app.add_subcommand("override", "replace the next action");
  override_cmd->add_option("id", id, "session id")->required();
  override_cmd->add_option("action", kind, "move_base | move_head | move_lift | remove | declare")
      ->required();
  override_cmd->add_option("index", arg, "pose/preset/level index, or object id")->required();
  auto* health = app.add_subcommand("health", "the server's health (grpc_health_probe codes)");
  auto* stats = app.add_subcommand("stats", "server statistics");
  stats->add_option("-o,--output", output, "table | json");
  try {
    app.parse(argc, argv);
  } catch (const CLI::ParseError& e) {
    return app.exit(e) == 0 ? 0 : 2;
  }
  auto channel = client::MakeChannel(c.connection);
  if (!channel.ok()) {
    std::fprintf(stderr, "ferret: %s\n", std::string(channel.status().message()).c_str());
    return 2;
  }
  c.channel = *channel;
  c.stub = v1::Ferret::NewStub(c.channel);
  if (*sessions) return Sessions(c, output, all);
  if (*show) return Show(c, id, output);
  if (*watch) return Watch(c, id);
  if (*belief) return Belief(c, id, png, width);
  if (*pause)
    return Control<v1::PauseSessionRequest>(c, id, &v1::Ferret::Stub::PauseSession, "paused");
  if (*resume) {
    return Control<v1::ResumeSessionRequest>(c, id, &v1::Ferret::Stub::ResumeSession, "resumed");
  }
  if (*close)
    return Control<v1::CloseSessionRequest>(c, id, &v1::Ferret::Stub::CloseSession, "closed");
  if (*override_cmd) return Override(c, id, kind, arg);
  if (*health) return Health(c);
  if (*stats) return Stats(c, output);
  return 2;
}
