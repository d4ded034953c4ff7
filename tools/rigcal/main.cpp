// SPDX-License-Identifier: Apache-2.0
#include <exception>
#include <iostream>

#include "tools/rigcal/command.h"

int main(int argc, char** argv) {
  try {
    return rigcal::cli::RunRigcal(std::vector<std::string>(argv + 1, argv + argc),
                                  {std::cout, std::cerr});
  } catch (const std::exception& e) {
    std::cerr << "rigcal: internal error: " << e.what() << '\n';
    return rigcal::cli::kExitFailed;
  }
}
