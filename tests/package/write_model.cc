// Writes a small random-weight tracking model (.dtq) for the package test.
#include <cstdio>
#include <string>

#include "quant/deeptam_graphs.h"
#include "quant/dtq_writer.h"

int main(int argc, char** argv) {
  if (argc < 2) return 2;
  deeptam::quant::NetConfig cfg;
  cfg.arch = "tracking1";
  cfg.width = 0.125;
  deeptam::quant::DtqWriter w;
  std::string error;
  if (deeptam::quant::build_network(cfg, deeptam::quant::random_weights(1), &w, &error) !=
          deeptam::Status::kOk ||
      w.write_file(argv[1], &error) != deeptam::Status::kOk) {
    std::fprintf(stderr, "write_model: %s\n", error.c_str());
    return 1;
  }
  return 0;
}
