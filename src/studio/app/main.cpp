// ropegrip-studio: the upper computer (docs/studio.md).
#include <QtCore/QCommandLineParser>
#include <QtCore/QTimer>
#include <QtWidgets/QApplication>
#include <cstdio>

#include "ropegrip/studio/app/main_window.hpp"

int main(int argc, char** argv) {
  QApplication app(argc, argv);
  QApplication::setApplicationName(QStringLiteral("ropegrip-studio"));
  QApplication::setApplicationVersion(QStringLiteral(ROPEGRIP_VERSION));
  QCommandLineParser cli;
  cli.setApplicationDescription(QStringLiteral(
      "ropegrip studio: connect to the gripper (serial port) or the virtual gripper, run grasps, "
      "watch, record and replay the force curves."));
  cli.addHelpOption();
  cli.addVersionOption();
  const QCommandLineOption port({QStringLiteral("port")},
                                QStringLiteral("connect to this serial port"),
                                QStringLiteral("PATH"));
  const QCommandLineOption baud({QStringLiteral("baud")}, QStringLiteral("baud rate (921600)"),
                                QStringLiteral("N"), QStringLiteral("921600"));
  const QCommandLineOption virt({QStringLiteral("virtual")},
                                QStringLiteral("connect to the virtual gripper (ropegrip-sil)"));
  const QCommandLineOption replay({QStringLiteral("replay")},
                                  QStringLiteral("open a recorded CSV and replay it"),
                                  QStringLiteral("CSV"));
  const QCommandLineOption shot({QStringLiteral("screenshot")},
                                QStringLiteral("after --replay: save the window as PNG and quit"),
                                QStringLiteral("PNG"));
  const QCommandLineOption png({QStringLiteral("export-png")},
                               QStringLiteral("after --replay: export the figures as PNG and quit"),
                               QStringLiteral("PNG"));
  cli.addOptions({port, baud, virt, replay, shot, png});
  cli.process(app);

  ropegrip::studio::app::MainWindow window;
  const bool batch = cli.isSet(shot) || cli.isSet(png);
  if (batch) {
    window.set_quiet_errors(true);
    if (!cli.isSet(replay)) {
      std::fprintf(stderr, "ropegrip-studio: --screenshot and --export-png need --replay CSV\n");
      return 2;
    }
  }
  window.show();
  if (cli.isSet(replay)) {
    QString why;
    if (!window.replay_file(cli.value(replay), &why) && batch) {
      std::fprintf(stderr, "ropegrip-studio: %s\n", qPrintable(why));
      return 1;
    }
  }
  if (cli.isSet(png)) {
    QString why;
    if (!window.export_png(cli.value(png), &why)) {
      std::fprintf(stderr, "ropegrip-studio: %s\n", qPrintable(why));
      return 1;
    }
  }
  if (cli.isSet(shot)) {
    QApplication::processEvents();
    if (!window.screenshot().save(cli.value(shot), "PNG")) {
      std::fprintf(stderr, "ropegrip-studio: cannot write %s\n", qPrintable(cli.value(shot)));
      return 1;
    }
  }
  if (batch) return 0;
  if (cli.isSet(port)) {
    bool ok = false;
    const int rate = cli.value(baud).toInt(&ok);
    if (!ok || rate <= 0) {
      std::fprintf(stderr, "ropegrip-studio: --baud %s: expected a positive number\n",
                   qPrintable(cli.value(baud)));
      return 2;
    }
    window.connect_serial(cli.value(port), rate);
  } else if (cli.isSet(virt)) {
    window.connect_virtual_gripper({});
  }
  return app.exec();
}
