#include "client/robot_session.h"

#include <algorithm>
#include <condition_variable>
#include <functional>
#include <mutex>
#include <random>
#include <thread>

#include <fmt/format.h>

namespace ferret::client {
// Cancels a step's stream when no answer came in time: one thread for the session's life,
// armed for each exchange (a thread per step cost a spawn and a join on every round trip).
class StepWatchdog {
 public:
  StepWatchdog() : thread_([this] { Loop(); }) {}
  ~StepWatchdog() {
    {
      std::lock_guard lock(mu_);
      stopping_ = true;
    }
    cv_.notify_all();
    thread_.join();
  }
  StepWatchdog(const StepWatchdog&) = delete;
  StepWatchdog& operator=(const StepWatchdog&) = delete;

  // `context` is cancelled unless Disarm() comes within `seconds`.
  void Arm(grpc::ClientContext* context, double seconds) {
    {
      std::lock_guard lock(mu_);
      context_ = context;
      fired_ = false;
      deadline_ = std::chrono::steady_clock::now() +
                  std::chrono::duration_cast<std::chrono::steady_clock::duration>(
                      std::chrono::duration<double>(seconds));
      ++generation_;
    }
    cv_.notify_all();
  }
  // Whether it fired. After it returns the context is no longer touched.
  bool Disarm() {
    std::lock_guard lock(mu_);
    context_ = nullptr;
    return fired_;
  }

 private:
  void Loop() {
    std::unique_lock lock(mu_);
    while (!stopping_) {
      if (context_ == nullptr) {
        cv_.wait(lock, [this] { return stopping_ || context_ != nullptr; });
        continue;
      }
      const std::uint64_t armed = generation_;
      if (cv_.wait_until(lock, deadline_, [&] {
            return stopping_ || context_ == nullptr || generation_ != armed;
          })) {
        continue;
      }
      fired_ = true;
      context_->TryCancel();  // under the lock: Disarm cannot return meanwhile
      context_ = nullptr;
    }
  }

  std::mutex mu_;
  std::condition_variable cv_;
  grpc::ClientContext* context_ = nullptr;
  std::chrono::steady_clock::time_point deadline_;
  std::uint64_t generation_ = 0;
  bool fired_ = false;
  bool stopping_ = false;
  std::thread thread_;  // last: starts once the rest is initialised
};

// How a stream that ended before its answer reads: a status the server gave (NOT_FOUND, ...),
// or UNAVAILABLE for a break, after which the step is resent. A proxy between robot and server
// (replicas, docker/haproxy.cfg) that cuts a stream ends it without a status ("No status
// received": UNKNOWN) or with an HTTP/2 reset (INTERNAL): breaks too.
absl::Status StreamEnded(const grpc::Status& s, const char* closed) {
  if (s.ok()) return absl::UnavailableError(closed);
  if (s.error_code() == grpc::StatusCode::UNKNOWN || s.error_code() == grpc::StatusCode::INTERNAL) {
    return absl::UnavailableError(fmt::format("the stream broke ({})", s.error_message()));
  }
  return FromGrpc(s);
}

absl::Status FromStepError(const v1::StepError& error) {
  std::string message = error.message();
  if (error.expected_sequence() != 0) {
    message += fmt::format(" (expected sequence {})", error.expected_sequence());
  }
  return {static_cast<absl::StatusCode>(error.code()), message};
}

namespace {

bool IsBreak(const absl::Status& s) {
  return s.code() == absl::StatusCode::kUnavailable || s.code() == absl::StatusCode::kCancelled;
}

// `call` until it succeeds or fails with other than a break, `options.max_reconnects` retries
// at most, with the steps' backoff.
absl::Status WithRetries(const RobotSessionOptions& options,
                         const std::function<absl::Status()>& call, int* retries) {
  double backoff = options.reconnect_backoff;
  for (int attempt = 0;; ++attempt) {
    absl::Status s = call();
    if (!IsBreak(s) || attempt >= options.max_reconnects) return s;
    ++*retries;
    std::this_thread::sleep_for(std::chrono::duration<double>(backoff));
    backoff = std::min(backoff * 2.0, 5.0);
  }
}

// Holds `observation` in `message` without copying it (a sensor frame is megabytes, and the
// message is serialized, not changed) until the guard goes, which is before `message` does.
class BorrowedObservation {
 public:
  BorrowedObservation(v1::ObservationMessage* message, const v1::Observation& observation)
      : message_(message) {
    // Read only: serialization does not change it.
    message_->unsafe_arena_set_allocated_observation(const_cast<v1::Observation*>(&observation));
  }
  ~BorrowedObservation() { (void)message_->unsafe_arena_release_observation(); }
  BorrowedObservation(const BorrowedObservation&) = delete;
  BorrowedObservation& operator=(const BorrowedObservation&) = delete;

 private:
  v1::ObservationMessage* message_;
};

}  // namespace

absl::StatusOr<std::unique_ptr<RobotSession>> RobotSession::Create(
    v1::Ferret::StubInterface* stub, const v1::SessionConfig& config,
    const RobotSessionOptions& options, const std::string& request_id) {
  v1::CreateSessionRequest request;
  *request.mutable_config() = config;
  // Without a request id of the caller's, one of ours: the create is then safe to resend after
  // a break (a server that created the session answers the resend with it), and a proxy in
  // front of replicas spreads creates by it.
  if (request_id.empty()) {
    static thread_local std::random_device device;
    request.set_request_id(fmt::format("robot-{:08x}{:08x}{:08x}", device(), device(), device()));
  } else {
    request.set_request_id(request_id);
  }
  v1::Session created;
  int retries = 0;
  const absl::Status made = WithRetries(
      options,
      [&] {
        grpc::ClientContext context;
        Authorize(options.connection, &context);
        RouteTo(request.request_id(), &context);
        context.set_deadline(std::chrono::system_clock::now() + std::chrono::seconds(30));
        return FromGrpc(stub->CreateSession(&context, request, &created));
      },
      &retries);
  if (!made.ok()) return made;
  auto s = Attach(stub, created.id(), options);
  if (s.ok()) (*s)->reconnects_ += retries;
  return s;
}

absl::StatusOr<std::unique_ptr<RobotSession>> RobotSession::Attach(
    v1::Ferret::StubInterface* stub, const std::string& session_id,
    const RobotSessionOptions& options) {
  std::unique_ptr<RobotSession> s(new RobotSession(stub, session_id, options));
  if (absl::Status st = WithRetries(
          options, [&] { return s->Open(); }, &s->reconnects_);
      !st.ok()) {
    return st;
  }
  s->next_sequence_ = s->session_.next_sequence();
  return s;
}

RobotSession::RobotSession(v1::Ferret::StubInterface* stub, std::string id,
                           RobotSessionOptions options)
    : stub_(stub),
      id_(std::move(id)),
      options_(std::move(options)),
      watchdog_(std::make_unique<StepWatchdog>()) {}

RobotSession::~RobotSession() { Drop(); }

void RobotSession::Drop() {
  if (!stream_) return;
  context_->TryCancel();
  (void)stream_->Finish();
  stream_.reset();
  context_.reset();
}

absl::Status RobotSession::Open() {
  Drop();
  context_ = std::make_unique<grpc::ClientContext>();
  Authorize(options_.connection, context_.get());
  RouteTo(id_, context_.get());
  stream_ = stub_->Connect(context_.get());
  v1::RobotMessage attach;
  attach.mutable_attach()->set_session_id(id_);
  v1::ServerMessage reply;
  if (!stream_->Write(attach) || !stream_->Read(&reply)) {
    grpc::Status s = stream_->Finish();
    stream_.reset();
    context_.reset();
    return StreamEnded(s, "the server closed the stream on attach");
  }
  if (!reply.has_attached()) return absl::InternalError("the server did not confirm the attach");
  session_ = reply.attached().session();
  return absl::OkStatus();
}

absl::StatusOr<v1::StepReply> RobotSession::Exchange(const v1::RobotMessage& message,
                                                     double timeout) {
  if (!stream_) {
    if (absl::Status s = Open(); !s.ok()) return s;
  }
  watchdog_->Arm(context_.get(), timeout);
  v1::ServerMessage reply;
  const bool answered = stream_->Write(message) && stream_->Read(&reply);
  const bool timed_out = watchdog_->Disarm();
  if (answered) {
    if (!reply.has_step()) return absl::InternalError("unexpected message on the stream");
    if (reply.step().has_error()) return FromStepError(reply.step().error());
    return reply.step();
  }
  grpc::Status s = stream_->Finish();
  stream_.reset();
  context_.reset();
  if (timed_out) {
    return absl::UnavailableError(fmt::format("no answer within {:.1f} s", timeout));
  }
  return StreamEnded(s, "the server closed the stream");
}

absl::StatusOr<v1::StepReply> RobotSession::Step(const v1::Observation& observation,
                                                 const v1::PlanningBudget& budget) {
  v1::RobotMessage message;
  v1::ObservationMessage* m = message.mutable_observation();
  m->set_sequence(next_sequence_);
  const BorrowedObservation borrowed(m, observation);
  *m->mutable_budget() = budget;
  double budget_seconds =
      budget.seconds() > 0.0 ? budget.seconds() : session_.config().default_budget().seconds();
  const double timeout =
      options_.step_timeout_seconds > 0.0 ? options_.step_timeout_seconds : budget_seconds + 30.0;
  double backoff = options_.reconnect_backoff;
  for (int attempt = 0;; ++attempt) {
    absl::StatusOr<v1::StepReply> reply = Exchange(message, timeout);
    if (reply.ok() || !IsBreak(reply.status()) || attempt >= options_.max_reconnects) {
      if (reply.ok()) next_sequence_ = reply->sequence() + 1;
      return reply;
    }
    ++reconnects_;
    std::this_thread::sleep_for(std::chrono::duration<double>(backoff));
    backoff = std::min(backoff * 2.0, 5.0);
  }
}

absl::Status RobotSession::SendAndDrop(const v1::Observation& observation,
                                       const v1::PlanningBudget& budget) {
  if (!stream_) {
    if (absl::Status s = Open(); !s.ok()) return s;
  }
  v1::RobotMessage message;
  v1::ObservationMessage* m = message.mutable_observation();
  m->set_sequence(next_sequence_);
  const BorrowedObservation borrowed(m, observation);
  *m->mutable_budget() = budget;
  v1::ServerMessage lost;
  const bool answered = stream_->Write(message) && stream_->Read(&lost);
  Drop();
  return answered ? absl::OkStatus() : absl::UnavailableError("the stream broke before the answer");
}

}  // namespace ferret::client
