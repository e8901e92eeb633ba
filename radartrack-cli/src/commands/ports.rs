//! `radartrack ports`: the serial ports with their USB description, and which one is the radar's CLI.
//!
//! serialport without libudev does not report USB interface names, so the ports are read from sysfs
//! directly: every `class/tty/<name>` whose `device` resolves into a USB device (an ancestor with
//! `idVendor`). The interface directory gives `interface` ("XDS110 Class Application/User UART"), the
//! device gives `idVendor`, `idProduct`, `manufacturer`, `product` and `serial`.

use std::{
    fs,
    io::Write as _,
    path::{Path, PathBuf},
};

use clap::Args;
use iwr1843_config::PortCandidate;

/// Arguments of `radartrack ports`.
#[derive(Debug, Args)]
pub(crate) struct PortsArgs {
    /// Print JSON instead of text.
    #[arg(long)]
    pub(crate) json: bool,
    /// The sysfs root to read (for tests against a fake tree).
    #[arg(long, default_value = "/sys", value_name = "DIR", hide = true)]
    pub(crate) sysfs_root: PathBuf,
    /// Where device nodes live (for tests against a fake tree).
    #[arg(long, default_value = "/dev", value_name = "DIR", hide = true)]
    pub(crate) dev_root: PathBuf,
}

/// One USB serial port.
#[derive(Debug, Clone, PartialEq, Eq, serde::Serialize)]
pub(crate) struct UsbPort {
    /// The device node, `/dev/ttyACM0`.
    pub(crate) path: String,
    /// `idVendor:idProduct`, e.g. `0451:bef3`.
    pub(crate) usb_id: String,
    pub(crate) manufacturer: String,
    pub(crate) product: String,
    pub(crate) serial: String,
    /// The USB interface's name, e.g. `XDS110 Class Application/User UART`.
    pub(crate) interface: String,
    /// What radartrack makes of it.
    pub(crate) role: &'static str,
}

impl UsbPort {
    /// The description port discovery matches on: interface, manufacturer and product.
    fn description(&self) -> String {
        [self.interface.as_str(), self.manufacturer.as_str(), self.product.as_str()]
            .into_iter()
            .filter(|s| !s.is_empty())
            .collect::<Vec<_>>()
            .join(" ")
    }
}

pub(crate) fn run(args: &PortsArgs) -> anyhow::Result<()> {
    let mut ports = usb_ports(&args.sysfs_root, &args.dev_root);
    let candidates: Vec<PortCandidate> = ports
        .iter()
        .map(|p| PortCandidate { path: p.path.clone(), description: p.description() })
        .collect();
    let cli = iwr1843_config::find_cli_port(&candidates).ok().map(|c| c.path.clone());
    for p in &mut ports {
        p.role = role(p, cli.as_deref());
    }
    let mut out = std::io::stdout().lock();
    if args.json {
        serde_json::to_writer_pretty(
            &mut out,
            &serde_json::json!({ "ports": ports, "radar_cli_port": cli }),
        )?;
        writeln!(out)?;
    } else {
        if ports.is_empty() {
            writeln!(out, "no USB serial ports")?;
        }
        for p in &ports {
            let serial =
                if p.serial.is_empty() { String::new() } else { format!(" #{}", p.serial) };
            let interface = if p.interface.is_empty() {
                "-".to_owned()
            } else {
                format!("\"{}\"", p.interface)
            };
            writeln!(
                out,
                "{}  {}  {}{serial}  {interface}  {}",
                p.path,
                p.usb_id,
                [p.manufacturer.as_str(), p.product.as_str()]
                    .into_iter()
                    .filter(|s| !s.is_empty())
                    .collect::<Vec<_>>()
                    .join(" "),
                p.role
            )?;
        }
        match &cli {
            Some(path) => writeln!(
                out,
                "radar CLI port: {path} (radartrack configure --serial {path} --cfg …)"
            )?,
            None => writeln!(
                out,
                "radar CLI port: none found (an IWR1843BOOST shows an XDS110 \"Application/User UART\"; is it plugged in and powered?)"
            )?,
        }
    }
    out.flush()?;
    Ok(())
}

fn role(p: &UsbPort, cli: Option<&str>) -> &'static str {
    let desc = p.description().to_ascii_lowercase();
    if cli == Some(p.path.as_str()) {
        "radar CLI port"
    } else if desc.contains("xds110") && desc.contains("auxiliary") {
        "radar data port (the SDK demo's TLV output; unused for raw capture)"
    } else if p.usb_id == "0451:fd03" {
        "DCA1000EVM FTDI (used by mmWave Studio only; radartrack talks to the card over Ethernet)"
    } else {
        "-"
    }
}

/// Every tty under `sysfs/class/tty` whose device is on USB, sorted by path.
pub(crate) fn usb_ports(sysfs: &Path, dev: &Path) -> Vec<UsbPort> {
    let Ok(entries) = fs::read_dir(sysfs.join("class").join("tty")) else { return Vec::new() };
    let mut ports: Vec<UsbPort> = entries
        .filter_map(Result::ok)
        .filter_map(|e| {
            let name = e.file_name().to_string_lossy().into_owned();
            usb_port(&e.path(), &dev.join(&name))
        })
        .collect();
    ports.sort_by(|a, b| a.path.cmp(&b.path));
    ports
}

fn usb_port(tty: &Path, node: &Path) -> Option<UsbPort> {
    let device = fs::canonicalize(tty.join("device")).ok()?;
    // ttyACM: `device` is the USB interface; ttyUSB: a child of it. The USB device is the first
    // ancestor with idVendor, the interface the first with bInterfaceNumber.
    let mut interface_dir = None;
    let mut usb_dir = None;
    for dir in device.ancestors().take(5) {
        if interface_dir.is_none() && dir.join("bInterfaceNumber").is_file() {
            interface_dir = Some(dir.to_path_buf());
        }
        if dir.join("idVendor").is_file() {
            usb_dir = Some(dir.to_path_buf());
            break;
        }
    }
    let usb = usb_dir?;
    let attr = |dir: &Path, name: &str| {
        fs::read_to_string(dir.join(name)).map(|s| s.trim().to_owned()).unwrap_or_default()
    };
    Some(UsbPort {
        path: node.to_string_lossy().into_owned(),
        usb_id: format!("{}:{}", attr(&usb, "idVendor"), attr(&usb, "idProduct")),
        manufacturer: attr(&usb, "manufacturer"),
        product: attr(&usb, "product"),
        serial: attr(&usb, "serial"),
        interface: interface_dir.map(|d| attr(&d, "interface")).unwrap_or_default(),
        role: "-",
    })
}

#[cfg(test)]
mod tests {
    use std::os::unix::fs::symlink;

    use super::*;

    /// A fake sysfs: an IWR1843BOOST's XDS110 (two ACM interfaces), a DCA1000's FTDI (ttyUSB under
    /// its interface) and a platform UART that is not on USB.
    pub(crate) fn fake_sysfs(root: &Path) {
        let usb = root.join("devices/pci0000:00/usb1/1-1");
        let write = |dir: &Path, name: &str, text: &str| {
            fs::create_dir_all(dir).unwrap();
            fs::write(dir.join(name), format!("{text}\n")).unwrap();
        };
        write(&usb, "idVendor", "0451");
        write(&usb, "idProduct", "bef3");
        write(&usb, "manufacturer", "Texas Instruments");
        write(&usb, "product", "XDS110 (03.00.00.25) Embed with CMSIS-DAP");
        write(&usb, "serial", "R0091049");
        for (n, name) in
            [(0, "XDS110 Class Application/User UART"), (3, "XDS110 Class Auxiliary Data Port")]
        {
            let intf = usb.join(format!("1-1:1.{n}"));
            write(&intf, "bInterfaceNumber", &format!("0{n}"));
            write(&intf, "interface", name);
        }
        let ftdi = root.join("devices/pci0000:00/usb1/1-2");
        write(&ftdi, "idVendor", "0451");
        write(&ftdi, "idProduct", "fd03");
        write(&ftdi, "product", "AR-DevPack-EVM-012");
        let ftdi_intf = ftdi.join("1-2:1.0");
        write(&ftdi_intf, "bInterfaceNumber", "00");
        fs::create_dir_all(ftdi_intf.join("ttyUSB0")).unwrap();
        let uart = root.join("devices/platform/serial8250");
        fs::create_dir_all(&uart).unwrap();
        let class = root.join("class/tty");
        for (tty, target) in [
            ("ttyACM0", usb.join("1-1:1.0")),
            ("ttyACM1", usb.join("1-1:1.3")),
            ("ttyUSB0", ftdi_intf.join("ttyUSB0")),
            ("ttyS0", uart),
        ] {
            fs::create_dir_all(class.join(tty)).unwrap();
            symlink(target, class.join(tty).join("device")).unwrap();
        }
        fs::create_dir_all(class.join("tty0")).unwrap();
    }

    #[test]
    fn reads_usb_ttys_with_their_interface_names_from_sysfs() {
        let dir = tempfile::tempdir().unwrap();
        fake_sysfs(dir.path());
        let ports = usb_ports(dir.path(), Path::new("/dev"));
        let paths: Vec<&str> = ports.iter().map(|p| p.path.as_str()).collect();
        assert_eq!(paths, ["/dev/ttyACM0", "/dev/ttyACM1", "/dev/ttyUSB0"]);
        assert_eq!(ports[0].interface, "XDS110 Class Application/User UART");
        assert_eq!(ports[0].usb_id, "0451:bef3");
        assert_eq!(ports[0].serial, "R0091049");
        assert_eq!(ports[2].usb_id, "0451:fd03");
        assert_eq!(ports[2].interface, "");
    }

    #[test]
    fn an_empty_or_missing_sysfs_has_no_ports() {
        let dir = tempfile::tempdir().unwrap();
        assert!(usb_ports(dir.path(), Path::new("/dev")).is_empty());
    }
}
