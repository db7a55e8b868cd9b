// Every message of ferret.v1 survives binary and JSON round trips with every field set. The
// messages are found through the descriptor pool, so a message added later is covered without
// touching this file.
#include <memory>
#include <string>
#include <vector>

#include <google/protobuf/descriptor.h>
#include <google/protobuf/dynamic_message.h>
#include <google/protobuf/util/json_util.h>
#include <google/protobuf/util/message_differencer.h>
#include <gtest/gtest.h>

#include "ferret/v1/service.grpc.pb.h"
#include "ferret/v1/service_mock.grpc.pb.h"

namespace {

namespace pb = google::protobuf;

const std::vector<std::string> kFiles = {"ferret/v1/geometry.proto",    "ferret/v1/scene.proto",
                                         "ferret/v1/observation.proto", "ferret/v1/action.proto",
                                         "ferret/v1/belief.proto",      "ferret/v1/session.proto",
                                         "ferret/v1/service.proto"};

std::vector<std::string> AllMessageNames() {
  // Test parameters are built during static initialisation; asking one message of each file for
  // its descriptor makes sure the files are in the pool by then.
  for (const pb::Descriptor* d :
       {ferret::v1::Vector3::descriptor(), ferret::v1::Workspace::descriptor(),
        ferret::v1::Observation::descriptor(), ferret::v1::Action::descriptor(),
        ferret::v1::Belief::descriptor(), ferret::v1::Session::descriptor(),
        ferret::v1::RobotMessage::descriptor()}) {
    (void)d;
  }
  std::vector<std::string> names;
  for (const std::string& file : kFiles) {
    const pb::FileDescriptor* fd = pb::DescriptorPool::generated_pool()->FindFileByName(file);
    if (fd == nullptr) {
      ADD_FAILURE() << file << " is not linked in";
      continue;
    }
    for (int i = 0; i < fd->message_type_count(); ++i) {
      names.push_back(fd->message_type(i)->full_name());
    }
  }
  return names;
}

// Sets every field (each member of a oneof in turn, so the last one wins) to a value that is
// not the default, recursing into sub-messages up to `depth`.
void Fill(pb::Message* msg, int depth, int* counter) {
  const pb::Descriptor* d = msg->GetDescriptor();
  const pb::Reflection* r = msg->GetReflection();
  for (int i = 0; i < d->field_count(); ++i) {
    const pb::FieldDescriptor* f = d->field(i);
    const int v = ++*counter;
    if (f->is_map()) {
      pb::Message* entry = r->AddMessage(msg, f);
      Fill(entry, depth, counter);
      continue;
    }
    const bool repeated = f->is_repeated();
    for (int k = 0; k < (repeated ? 2 : 1); ++k) {
      switch (f->cpp_type()) {
        case pb::FieldDescriptor::CPPTYPE_INT32:
          repeated ? r->AddInt32(msg, f, v + k) : r->SetInt32(msg, f, v);
          break;
        case pb::FieldDescriptor::CPPTYPE_INT64:
          repeated ? r->AddInt64(msg, f, v + k) : r->SetInt64(msg, f, v);
          break;
        case pb::FieldDescriptor::CPPTYPE_UINT32:
          repeated ? r->AddUInt32(msg, f, v + k) : r->SetUInt32(msg, f, v);
          break;
        case pb::FieldDescriptor::CPPTYPE_UINT64:
          repeated ? r->AddUInt64(msg, f, v + k) : r->SetUInt64(msg, f, v);
          break;
        case pb::FieldDescriptor::CPPTYPE_DOUBLE:
          repeated ? r->AddDouble(msg, f, v + 0.25 + k) : r->SetDouble(msg, f, v + 0.25);
          break;
        case pb::FieldDescriptor::CPPTYPE_FLOAT:
          repeated ? r->AddFloat(msg, f, v + 0.5f + k) : r->SetFloat(msg, f, v + 0.5f);
          break;
        case pb::FieldDescriptor::CPPTYPE_BOOL:
          repeated ? r->AddBool(msg, f, true) : r->SetBool(msg, f, true);
          break;
        case pb::FieldDescriptor::CPPTYPE_STRING: {
          std::string s = f->type() == pb::FieldDescriptor::TYPE_BYTES
                              ? std::string("\x00\xff\x01", 3) + std::to_string(v + k)
                              : "value-" + std::to_string(v + k);
          repeated ? r->AddString(msg, f, s) : r->SetString(msg, f, s);
          break;
        }
        case pb::FieldDescriptor::CPPTYPE_ENUM: {
          const pb::EnumDescriptor* e = f->enum_type();
          const pb::EnumValueDescriptor* ev = e->value(e->value_count() - 1);
          repeated ? r->AddEnum(msg, f, ev) : r->SetEnum(msg, f, ev);
          break;
        }
        case pb::FieldDescriptor::CPPTYPE_MESSAGE:
          if (depth > 0) {
            pb::Message* sub = repeated ? r->AddMessage(msg, f) : r->MutableMessage(msg, f);
            Fill(sub, depth - 1, counter);
          }
          break;
      }
    }
  }
}

class RoundTripTest : public testing::TestWithParam<std::string> {};

TEST_P(RoundTripTest, BinaryAndJsonRoundTripsKeepEveryField) {
  const pb::Descriptor* d = pb::DescriptorPool::generated_pool()->FindMessageTypeByName(GetParam());
  ASSERT_NE(d, nullptr);
  const pb::Message* prototype = pb::MessageFactory::generated_factory()->GetPrototype(d);
  ASSERT_NE(prototype, nullptr);
  std::unique_ptr<pb::Message> original(prototype->New());
  int counter = 0;
  Fill(original.get(), 4, &counter);
  if (d->field_count() > 0) {
    ASSERT_GT(original->ByteSizeLong(), 0u);
  }

  std::string wire;
  ASSERT_TRUE(original->SerializeToString(&wire));
  std::unique_ptr<pb::Message> parsed(prototype->New());
  ASSERT_TRUE(parsed->ParseFromString(wire));
  EXPECT_TRUE(pb::util::MessageDifferencer::Equals(*original, *parsed))
      << "binary: " << original->ShortDebugString() << "\nvs\n"
      << parsed->ShortDebugString();

  std::string json;
  ASSERT_TRUE(pb::util::MessageToJsonString(*original, &json).ok());
  std::unique_ptr<pb::Message> from_json(prototype->New());
  ASSERT_TRUE(pb::util::JsonStringToMessage(json, from_json.get()).ok()) << json;
  EXPECT_TRUE(pb::util::MessageDifferencer::Equals(*original, *from_json)) << json;
}

INSTANTIATE_TEST_SUITE_P(FerretV1, RoundTripTest, testing::ValuesIn(AllMessageNames()),
                         [](const testing::TestParamInfo<std::string>& p) {
                           return p.param.substr(p.param.rfind('.') + 1);
                         });

TEST(WireApiTest, CoversTheConceptsOfTheArchitecture) {
  // The RPCs the architecture names, on the one service.
  const pb::ServiceDescriptor* s =
      pb::DescriptorPool::generated_pool()->FindServiceByName("ferret.v1.Ferret");
  ASSERT_NE(s, nullptr);
  for (const char* rpc : {"CreateSession", "GetSession", "ListSessions", "CloseSession", "Connect",
                          "Step", "GetBelief", "WatchSession", "PauseSession", "ResumeSession",
                          "OverrideNextAction", "GetServerStats"}) {
    EXPECT_NE(s->FindMethodByName(rpc), nullptr) << rpc;
  }
  const pb::MethodDescriptor* connect = s->FindMethodByName("Connect");
  ASSERT_NE(connect, nullptr);
  EXPECT_TRUE(connect->client_streaming());
  EXPECT_TRUE(connect->server_streaming());
  EXPECT_TRUE(s->FindMethodByName("WatchSession")->server_streaming());
}

TEST(WireApiTest, MockStubIsGenerated) {
  // generate_mock_code=true: user code can test against the stub interface.
  ferret::v1::MockFerretStub stub;
  ferret::v1::Ferret::StubInterface* base = &stub;
  EXPECT_NE(base, nullptr);
}

}  // namespace
