// Loads a model through the installed header-only library; exit 0 if it loads.
#include <cstdio>

#include "nmd/infer.hpp"

int main(int argc, char** argv) {
  nmd::infer::Model model;
  const nmd::infer::Status s = argc == 2 ? model.load_file(argv[1]) : nmd::infer::Status{};
  if (argc != 2 || !s) {
    std::fprintf(stderr, "consumer_cpp: %s\n", argc == 2 ? s.message : "usage: consumer_cpp MODEL");
    return 1;
  }
  std::printf("consumer_cpp: %zu joints\n", model.joint_names().size());
  return 0;
}
