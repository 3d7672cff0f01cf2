// dcgait robot client: one gait query from C++, then the best beam as joint targets.
//
//   robot_client <robot_inference.pt> <cpg.pt> <obstacle_height_m> <behavior_index>
//                <18 leg lengths, m: LF coxa femur tibia, LM ..., RB ...>
//                [--steps N] [--bench N]
//
// Prints, each number with 17 significant digits (so that Python can compare bit for bit):
//   log_likelihood <width values, best first>
//   params <48 values of the best beam>
//   targets <N + 1> <(N + 1) x 18 joint targets, radians, URDF joint order>
// With --bench N it instead times N single queries and prints their median and p99 in ms.
//
// A bad input (a length outside the bounds, a NaN, a wrong shape...) is refused by the
// exported module itself: this client prints its one-line message and exits with status 2.
//
// Threads: a robot's query is a few small matrix products; torch's default intra-op pool
// (one thread per core) only adds hand-offs, and on a core shared with the controller a
// descheduled worker stalls every parallel op (milliseconds instead of microseconds). So
// the client runs torch with one thread, set before the first op.
//
// Inference mode: the query runs under c10::InferenceMode rather than NoGradGuard. Its
// tensors skip autograd's version counters and view tracking, which on a query of ~80
// small ops is a sixth of the time (scripts/bench_inference.py prints both).
#include <ATen/Parallel.h>
#include <torch/script.h>

#include <algorithm>
#include <chrono>
#include <cstdio>
#include <cstdlib>
#include <string>
#include <vector>

namespace {

void print_row(const char* name, const at::Tensor& values) {
  auto v = values.contiguous().to(at::kDouble);
  const double* p = v.data_ptr<double>();
  std::printf("%s", name);
  for (int64_t i = 0; i < v.numel(); ++i) std::printf(" %.17g", p[i]);
  std::printf("\n");
}

// The last line of a TorchScript error is the module's own message, after its type.
std::string last_line(const std::string& what) {
  std::string text = what;
  while (!text.empty() && (text.back() == '\n' || text.back() == ' ')) text.pop_back();
  auto at = text.rfind('\n');
  std::string line = at == std::string::npos ? text : text.substr(at + 1);
  const std::string type = "builtins.ValueError: ";
  return line.rfind(type, 0) == 0 ? line.substr(type.size()) : line;
}

int usage() {
  std::fprintf(stderr,
               "usage: robot_client <robot_inference.pt> <cpg.pt> <obstacle_height_m> "
               "<behavior_index> <18 leg lengths, m> [--steps N] [--bench N]\n");
  return 64;
}

}  // namespace

int main(int argc, char** argv) {
  if (argc < 23) return usage();
  at::set_num_threads(1);
  int64_t steps = 120, bench = 0;
  for (int i = 23; i + 1 < argc; i += 2) {
    std::string flag = argv[i];
    if (flag == "--steps") steps = std::atoll(argv[i + 1]);
    else if (flag == "--bench") bench = std::atoll(argv[i + 1]);
    else return usage();
  }
  const auto f64 = torch::TensorOptions().dtype(torch::kFloat64);
  auto lengths = torch::empty({1, 6, 3}, f64);
  for (int i = 0; i < 18; ++i) lengths.view({18})[i] = std::strtod(argv[5 + i], nullptr);
  auto height = torch::full({1}, std::strtod(argv[3], nullptr), f64);
  auto behavior = torch::full({1}, std::atoll(argv[4]), torch::kLong);

  torch::jit::Module inference, cpg;
  torch::jit::ExtraFilesMap cpg_files{{"cpg.json", ""}};
  try {
    inference = torch::jit::load(argv[1]);
    cpg = torch::jit::load(argv[2], c10::nullopt, cpg_files);
  } catch (const c10::Error& e) {
    std::fprintf(stderr, "error: cannot load the artifacts: %s\n", e.what_without_backtrace());
    return 1;
  }
  inference.eval();
  c10::InferenceMode inference_mode;
  std::vector<torch::jit::IValue> query{lengths, height, behavior};
  c10::intrusive_ptr<c10::ivalue::Tuple> beams;
  try {
    beams = inference.forward(query).toTuple();
  } catch (const std::exception& e) {  // the module's checks raise torch::jit::JITException
    std::fprintf(stderr, "error: %s\n", last_line(e.what()).c_str());
    return 2;
  }
  if (bench > 0) {
    std::vector<double> ms;
    ms.reserve(bench);
    for (int64_t i = 0; i < bench; ++i) {
      auto start = std::chrono::steady_clock::now();
      inference.forward(query);
      ms.push_back(std::chrono::duration<double, std::milli>(
                       std::chrono::steady_clock::now() - start).count());
    }
    std::sort(ms.begin(), ms.end());
    std::printf("queries %lld median_ms %.6f p99_ms %.6f\n", static_cast<long long>(bench),
                ms[ms.size() / 2], ms[std::min(ms.size() - 1, ms.size() * 99 / 100)]);
    return 0;
  }
  auto params = beams->elements()[0].toTensor();  // 1 x width x 48
  auto log_likelihood = beams->elements()[1].toTensor();
  auto best = params.select(1, 0);  // 1 x 48
  // The control period the gaits were learned at (cpg.json: "control_hz": 120, ...).
  const std::string& constants = cpg_files["cpg.json"];
  auto key = constants.find("\"control_hz\":");
  double control_hz = key == std::string::npos
                          ? 120.0 : std::strtod(constants.c_str() + key + 13, nullptr);
  auto cycle = cpg.get_method("integrate")({best, steps, 1.0 / control_hz}).toTuple();
  auto targets = cpg.get_method("joint_targets")(
      {cycle->elements()[0], cycle->elements()[1]}).toTensor();  // 1 x (steps + 1) x 18
  print_row("log_likelihood", log_likelihood[0]);
  print_row("params", best[0]);
  std::printf("targets %lld", static_cast<long long>(targets.size(1)));
  print_row("", targets[0]);
  return 0;
}
