// One QApplication (widgets, charts) for a test process: the studio's
// window and figure tests need a GUI application, headless under the
// offscreen platform (tests/studio/studio_tests.cmake).
#pragma once

#include <QtWidgets/QApplication>

namespace ropegrip::studio::testing {

inline QApplication& widgets_app() {
  static int argc = 1;
  static char arg0[] = "studio_test";
  static char* argv[] = {arg0, nullptr};
  static QApplication* a = new QApplication(argc, argv);
  return *a;
}

}  // namespace ropegrip::studio::testing
