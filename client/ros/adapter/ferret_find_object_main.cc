// ferret_find_object: sends one find_object goal to a ferret_ros_bridge and prints how it went,
// for a terminal and for scripts:
//
//   ferret_find_object [--class NAME] [--timeout S] [--json] TARGET_IMAGE...
//
// "goal active" and a line per step go to stderr as the search runs; the result goes to stdout, as
// one JSON object with --json: {"status": "found", "message", "session_id", "steps", "object_id",
// "probability", "actions": [each planned action's name], and per step "step_seconds",
// "server_seconds", "latency_seconds", "bridge_seconds" (the feedback's)}. Exits 0 when the target
// was declared, 1 when the search stopped without, 2 on failure or timeout. Standard ROS remapping
// applies (find_object:=/robot/find_object).
#include <cstdio>
#include <fstream>
#include <mutex>
#include <string>
#include <vector>

#include <actionlib/client/simple_action_client.h>
#include <ferret_msgs/FindObjectAction.h>
#include <ferret_msgs/PlannedAction.h>
#include <ros/ros.h>

#include <nlohmann/json.hpp>

namespace {

const char* StatusName(std::uint8_t s) {
  switch (s) {
    case ferret_msgs::FindObjectResult::FOUND:
      return "found";
    case ferret_msgs::FindObjectResult::STOPPED:
      return "stopped";
    case ferret_msgs::FindObjectResult::PREEMPTED:
      return "preempted";
    default:
      return "failed";
  }
}

}  // namespace

int main(int argc, char** argv) {
  ros::init(argc, argv, "ferret_find_object", ros::init_options::AnonymousName);
  std::vector<std::string> args;
  ros::removeROSArgs(argc, argv, args);
  ferret_msgs::FindObjectGoal goal;
  double timeout = 600;
  bool json = false;
  for (std::size_t i = 1; i < args.size(); ++i) {
    const std::string& a = args[i];
    if (a == "--class" && i + 1 < args.size()) {
      goal.target_class = args[++i];
    } else if (a == "--timeout" && i + 1 < args.size()) {
      timeout = std::stod(args[++i]);
    } else if (a == "--json") {
      json = true;
    } else if (!a.empty() && a[0] == '-') {
      std::fprintf(stderr,
                   "usage: ferret_find_object [--class NAME] [--timeout S] [--json] "
                   "TARGET_IMAGE...\n");
      return 2;
    } else {
      std::ifstream in(a, std::ios::binary | std::ios::ate);
      if (!in) {
        std::fprintf(stderr, "ferret_find_object: cannot read %s\n", a.c_str());
        return 2;
      }
      sensor_msgs::CompressedImage image;
      image.format = a.size() > 4 && a.substr(a.size() - 4) == ".png" ? "png" : "jpeg";
      image.data.resize(static_cast<std::size_t>(in.tellg()));
      in.seekg(0);
      in.read(reinterpret_cast<char*>(image.data.data()),
              static_cast<std::streamsize>(image.data.size()));
      goal.target_images.push_back(image);
    }
  }

  ros::NodeHandle nh;
  std::mutex mu;  // the spinner's callbacks fill these, main prints them
  std::vector<std::string> actions;
  std::vector<double> step_seconds, server_seconds, latency_seconds, bridge_seconds;
  ros::Subscriber planned = nh.subscribe<ferret_msgs::PlannedAction>(
      "planned_action", 100, [&](const ferret_msgs::PlannedActionConstPtr& a) {
        std::lock_guard<std::mutex> lock(mu);
        actions.push_back(a->name);
      });
  ros::AsyncSpinner spinner(1);
  spinner.start();
  actionlib::SimpleActionClient<ferret_msgs::FindObjectAction> client(nh, "find_object", false);
  if (!client.waitForServer(ros::Duration(timeout))) {
    std::fprintf(stderr, "ferret_find_object: no find_object server within %.0f s\n", timeout);
    return 2;
  }
  client.sendGoal(
      goal, {}, [] { std::fprintf(stderr, "ferret_find_object: goal active\n"); },
      [&](const ferret_msgs::FindObjectFeedbackConstPtr& f) {
        std::lock_guard<std::mutex> lock(mu);
        step_seconds.push_back(f->step_seconds);
        server_seconds.push_back(f->server_seconds);
        latency_seconds.push_back(f->latency_seconds);
        bridge_seconds.push_back(f->bridge_seconds);
        std::fprintf(stderr, "step %u: %s  P=%.3f (object %llu, %u known)  %.3f s\n", f->step,
                     f->action.c_str(), f->best_target_probability,
                     static_cast<unsigned long long>(f->best_object_id), f->objects,
                     f->step_seconds);
      });
  if (!client.waitForResult(ros::Duration(timeout))) {
    // Cancelled: the bridge closes the session and answers "preempted" (printed below).
    std::fprintf(stderr, "ferret_find_object: no result within %g s: cancelling\n", timeout);
    client.cancelGoal();
    if (!client.waitForResult(ros::Duration(10))) {
      std::fprintf(stderr, "ferret_find_object: the bridge did not answer the cancel\n");
      return 2;
    }
  }
  const ferret_msgs::FindObjectResultConstPtr r = client.getResult();
  // The planned actions come on a topic of their own: wait (briefly) until each step's is in.
  for (int i = 0; i < 100; ++i) {
    {
      std::lock_guard<std::mutex> lock(mu);
      if (actions.size() >= r->steps) break;
    }
    ros::Duration(0.01).sleep();
  }
  std::lock_guard<std::mutex> lock(mu);
  if (json) {
    const nlohmann::json out = {{"status", StatusName(r->status)},
                                {"message", r->message},
                                {"session_id", r->session_id},
                                {"steps", r->steps},
                                {"object_id", r->object_id},
                                {"probability", r->probability},
                                {"actions", actions},
                                {"step_seconds", step_seconds},
                                {"server_seconds", server_seconds},
                                {"latency_seconds", latency_seconds},
                                {"bridge_seconds", bridge_seconds}};
    std::printf("%s\n", out.dump().c_str());
  } else {
    std::printf("%s after %u steps: %s\n", StatusName(r->status), r->steps, r->message.c_str());
  }
  if (r->status == ferret_msgs::FindObjectResult::FOUND) return 0;
  return r->status == ferret_msgs::FindObjectResult::STOPPED ? 1 : 2;
}
