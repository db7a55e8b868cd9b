#include "tests/server/integration/bad_input_matrix.h"

#include <chrono>
#include <cstdint>
#include <functional>
#include <limits>
#include <set>
#include <utility>

#include <fmt/format.h>
#include <google/protobuf/descriptor.h>
#include <google/protobuf/message.h>
#include <google/protobuf/reflection.h>

#include "client/convert/scene_convert.h"
#include "tests/server/integration/rpc_helpers.h"

namespace ferret::testing {
namespace {

using google::protobuf::FieldDescriptor;
using google::protobuf::Message;

// One numeric field of a message, as a path of (field, index) pairs from the root.
struct FieldPath {
  std::vector<std::pair<const FieldDescriptor*, int>> steps;  // index -1: a singular field
  std::string name;
};

// The leaf message holding the path's last field (created on the way where unset).
Message* Leaf(Message* root, const FieldPath& path) {
  Message* m = root;
  for (std::size_t i = 0; i + 1 < path.steps.size(); ++i) {
    const auto& [f, index] = path.steps[i];
    m = index < 0 ? m->GetReflection()->MutableMessage(m, f)
                  : m->GetReflection()->MutableRepeatedMessage(m, f, index);
  }
  return m;
}

bool IsNumeric(const FieldDescriptor* f) {
  switch (f->cpp_type()) {
    case FieldDescriptor::CPPTYPE_DOUBLE:
    case FieldDescriptor::CPPTYPE_FLOAT:
    case FieldDescriptor::CPPTYPE_INT32:
    case FieldDescriptor::CPPTYPE_INT64:
    case FieldDescriptor::CPPTYPE_UINT32:
    case FieldDescriptor::CPPTYPE_UINT64:
    case FieldDescriptor::CPPTYPE_ENUM:
      return true;
    default:
      return false;
  }
}

// Every numeric field reachable from `m`: singular sub-messages (set or not, to `depth`
// levels) and the first element of repeated ones that hold any; repeated numbers by their
// first element. `skip`: field names left alone (ids and sequence numbers).
void CollectFields(const Message& m, const std::set<std::string>& skip, const FieldPath& prefix,
                   int depth, std::vector<FieldPath>* out) {
  const auto* d = m.GetDescriptor();
  const auto* r = m.GetReflection();
  for (int i = 0; i < d->field_count(); ++i) {
    const FieldDescriptor* f = d->field(i);
    if (skip.count(f->name()) > 0 || f->is_map()) continue;
    FieldPath path = prefix;
    if (!path.name.empty()) path.name += '.';
    path.name.append(f->name());
    if (f->cpp_type() == FieldDescriptor::CPPTYPE_MESSAGE) {
      if (depth == 0) continue;
      if (f->is_repeated()) {
        if (r->FieldSize(m, f) == 0) continue;
        path.steps.emplace_back(f, 0);
        path.name += "[0]";
        CollectFields(r->GetRepeatedMessage(m, f, 0), skip, path, depth - 1, out);
      } else {
        path.steps.emplace_back(f, -1);
        CollectFields(r->GetMessage(m, f), skip, path, depth - 1, out);
      }
      continue;
    }
    if (!IsNumeric(f)) continue;
    if (f->is_repeated()) {
      if (r->FieldSize(m, f) == 0) continue;
      path.steps.emplace_back(f, 0);
      path.name += "[0]";
    } else {
      path.steps.emplace_back(f, -1);
    }
    out->push_back(std::move(path));
  }
}

struct BadValue {
  std::string name;
  bool non_finite = false;  // NaN or an infinity: always INVALID_ARGUMENT
  std::function<bool(Message*, const FieldDescriptor*, int)> set;  // false: not for this type
};

template <typename T>
void SetNumber(Message* m, const FieldDescriptor* f, int index, T v) {
  const auto* r = m->GetReflection();
  switch (f->cpp_type()) {
    case FieldDescriptor::CPPTYPE_DOUBLE:
      index < 0 ? r->SetDouble(m, f, static_cast<double>(v))
                : r->SetRepeatedDouble(m, f, index, static_cast<double>(v));
      break;
    case FieldDescriptor::CPPTYPE_FLOAT:
      index < 0 ? r->SetFloat(m, f, static_cast<float>(v))
                : r->SetRepeatedFloat(m, f, index, static_cast<float>(v));
      break;
    case FieldDescriptor::CPPTYPE_INT32:
      index < 0 ? r->SetInt32(m, f, static_cast<std::int32_t>(v))
                : r->SetRepeatedInt32(m, f, index, static_cast<std::int32_t>(v));
      break;
    case FieldDescriptor::CPPTYPE_INT64:
      index < 0 ? r->SetInt64(m, f, static_cast<std::int64_t>(v))
                : r->SetRepeatedInt64(m, f, index, static_cast<std::int64_t>(v));
      break;
    case FieldDescriptor::CPPTYPE_UINT32:
      index < 0 ? r->SetUInt32(m, f, static_cast<std::uint32_t>(v))
                : r->SetRepeatedUInt32(m, f, index, static_cast<std::uint32_t>(v));
      break;
    case FieldDescriptor::CPPTYPE_UINT64:
      index < 0 ? r->SetUInt64(m, f, static_cast<std::uint64_t>(v))
                : r->SetRepeatedUInt64(m, f, index, static_cast<std::uint64_t>(v));
      break;
    case FieldDescriptor::CPPTYPE_ENUM:
      index < 0 ? r->SetEnumValue(m, f, static_cast<int>(v))
                : r->SetRepeatedEnumValue(m, f, index, static_cast<int>(v));
      break;
    default:
      break;
  }
}

bool IsFloating(const FieldDescriptor* f) {
  return f->cpp_type() == FieldDescriptor::CPPTYPE_DOUBLE ||
         f->cpp_type() == FieldDescriptor::CPPTYPE_FLOAT;
}

std::vector<BadValue> BadValues() {
  const double inf = std::numeric_limits<double>::infinity();
  auto floating = [](double v) {
    return [v](Message* m, const FieldDescriptor* f, int i) {
      if (!IsFloating(f)) return false;
      SetNumber(m, f, i, v);
      return true;
    };
  };
  auto any = [](double floating_value, std::int64_t integer_value) {
    return [=](Message* m, const FieldDescriptor* f, int i) {
      if (IsFloating(f)) {
        SetNumber(m, f, i, floating_value);
      } else {
        SetNumber(m, f, i, integer_value);
      }
      return true;
    };
  };
  return {
      {"NaN", true, floating(std::numeric_limits<double>::quiet_NaN())},
      {"+inf", true, floating(inf)},
      {"-inf", true, floating(-inf)},
      {"negative", false, any(-1.0, -1)},
      {"zero", false, any(0.0, 0)},
      // Beyond every limit of the API (for unsigned fields their largest value): the limit + 1
      // of each numbered limit, and then some.
      {"huge", false, any(1e12, std::numeric_limits<std::int64_t>::max())},
      {"2^31", false, any(2147483648.0, std::int64_t{1} << 31)},
  };
}

// Codes a refused input may get; anything else (UNKNOWN, INTERNAL, UNAVAILABLE: a crash)
// fails the row.
bool IsClean(grpc::StatusCode c) {
  return c == grpc::OK || c == grpc::INVALID_ARGUMENT || c == grpc::RESOURCE_EXHAUSTED ||
         c == grpc::FAILED_PRECONDITION || c == grpc::OUT_OF_RANGE;
}

}  // namespace

MatrixResult RunBadInputMatrix(v1::Ferret::Stub& stub, const sim::Scene& scene) {
  MatrixResult result;
  v1::CreateSessionRequest create;
  *create.mutable_config() = client::SessionConfigFor(scene);
  create.mutable_config()->mutable_default_budget()->set_simulations(50);
  create.mutable_config()->mutable_target()->mutable_expected_size()->set_x(0.08);
  std::vector<FieldPath> config_fields;
  CollectFields(create, {"request_id", "seed"}, {}, 5, &config_fields);

  v1::StepRequest step;
  step.set_sequence(1);
  *step.mutable_observation() = FirstObservation(scene);
  step.mutable_budget()->set_simulations(50);
  std::vector<FieldPath> step_fields;
  CollectFields(step, {"session_id", "sequence"}, {}, 5, &step_fields);

  v1::OverrideNextActionRequest override_request;
  override_request.mutable_action()->mutable_move_base()->set_index(0);
  std::vector<FieldPath> override_fields;
  CollectFields(override_request, {"session_id"}, {}, 4, &override_fields);
  result.create_fields = config_fields.size();
  result.step_fields = step_fields.size();
  result.override_fields = override_fields.size();
  int& rows = result.rows;
  auto fail = [&](const std::string& row, const grpc::Status& st) {
    result.failures.push_back(
        fmt::format("{}: code {}, {}", row, static_cast<int>(st.error_code()), st.error_message()));
  };
  auto check = [&](const std::string& row, const BadValue& value, const grpc::Status& st) {
    if ((value.non_finite && st.error_code() != grpc::INVALID_ARGUMENT) ||
        !IsClean(st.error_code())) {
      fail(row, st);
    }
  };
  auto fresh_session = [&] {
    grpc::ClientContext ctx;
    v1::Session s;
    const grpc::Status st = stub.CreateSession(&ctx, create, &s);
    if (!st.ok()) fail("CreateSession of the matrix's own session", st);
    return s.id();
  };
  std::string session = fresh_session();
  for (const BadValue& value : BadValues()) {
    for (const FieldPath& path : config_fields) {
      v1::CreateSessionRequest bad = create;
      Message* leaf = Leaf(&bad, path);
      if (!value.set(leaf, path.steps.back().first, path.steps.back().second)) continue;
      ++rows;
      grpc::ClientContext ctx;
      ctx.set_deadline(std::chrono::system_clock::now() + std::chrono::seconds(20));
      v1::Session created;
      const grpc::Status st = stub.CreateSession(&ctx, bad, &created);
      const std::string row = fmt::format("CreateSession {} = {}", path.name, value.name);
      check(row, value, st);
      if (!st.ok()) continue;
      // Accepted: its first step must be answered cleanly too.
      v1::StepReply reply;
      v1::PlanningBudget budget;
      budget.set_simulations(50);
      const grpc::Status stepped =
          Step(stub, created.id(), 1, FirstObservation(scene), &reply, budget);
      if (!IsClean(stepped.error_code())) fail(row + ", its first step", stepped);
      if (const grpc::StatusCode closed = CloseSession(stub, created.id()); closed != grpc::OK) {
        fail(row + ", closing it", grpc::Status(closed, ""));
      }
    }
    for (const FieldPath& path : step_fields) {
      v1::StepRequest bad = step;
      bad.set_session_id(session);
      Message* leaf = Leaf(&bad, path);
      if (!value.set(leaf, path.steps.back().first, path.steps.back().second)) continue;
      ++rows;
      grpc::ClientContext ctx;
      ctx.set_deadline(std::chrono::system_clock::now() + std::chrono::seconds(20));
      v1::StepReply reply;
      const grpc::Status st = stub.Step(&ctx, bad, &reply);
      check(fmt::format("Step {} = {}", path.name, value.name), value, st);
      if (st.ok()) {
        (void)CloseSession(stub, session);
        session = fresh_session();
      }
    }
    for (const FieldPath& path : override_fields) {
      v1::OverrideNextActionRequest bad = override_request;
      bad.set_session_id(session);
      Message* leaf = Leaf(&bad, path);
      if (!value.set(leaf, path.steps.back().first, path.steps.back().second)) continue;
      ++rows;
      grpc::ClientContext ctx;
      v1::Session s;
      const grpc::Status st = stub.OverrideNextAction(&ctx, bad, &s);
      if (!IsClean(st.error_code())) {
        fail(fmt::format("OverrideNextAction {} = {}", path.name, value.name), st);
      }
    }
  }
  (void)CloseSession(stub, session);
  return result;
}

grpc::StatusCode CloseSession(v1::Ferret::Stub& stub, const std::string& id) {
  grpc::ClientContext ctx;
  ctx.set_deadline(std::chrono::system_clock::now() + std::chrono::seconds(20));
  v1::CloseSessionRequest request;
  request.set_session_id(id);
  v1::Session s;
  return stub.CloseSession(&ctx, request, &s).error_code();
}

}  // namespace ferret::testing
