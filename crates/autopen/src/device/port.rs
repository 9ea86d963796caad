//! Real serial ports: opening one as a [`Link`], listing the ports the system has, and
//! choosing the plotter's port with `--port auto`.

use super::DeviceError;
use super::link::Link;
use std::io::{Read, Write};
use std::time::{Duration, Instant};

/// A serial port as a [`Link`], on the wall clock.
pub struct SerialLink {
    port: Box<dyn serialport::SerialPort>,
    name: String,
    start: Instant,
}

impl SerialLink {
    /// Open `path` at `baud` (8N1, no flow control).
    pub fn open(path: &str, baud: u32) -> Result<Self, DeviceError> {
        let port = serialport::new(path, baud)
            .timeout(Duration::from_millis(50))
            .open()
            .map_err(|e| DeviceError::Open {
                port: path.to_string(),
                message: e.to_string(),
            })?;
        Ok(SerialLink {
            port,
            name: path.to_string(),
            start: Instant::now(),
        })
    }

    fn io_error(&self, e: std::io::Error) -> DeviceError {
        use std::io::ErrorKind as K;
        match e.kind() {
            K::BrokenPipe | K::NotConnected | K::UnexpectedEof | K::ConnectionReset => {
                DeviceError::Disconnected(self.name.clone())
            }
            _ if e.raw_os_error() == Some(5) => DeviceError::Disconnected(self.name.clone()),
            _ => DeviceError::Io {
                port: self.name.clone(),
                message: e.to_string(),
            },
        }
    }
}

impl Link for SerialLink {
    fn write(&mut self, data: &[u8]) -> Result<(), DeviceError> {
        self.port.write_all(data).map_err(|e| self.io_error(e))?;
        self.port.flush().map_err(|e| self.io_error(e))
    }

    fn read(&mut self, buf: &mut [u8], timeout: Duration) -> Result<usize, DeviceError> {
        let _ = self.port.set_timeout(timeout.max(Duration::from_millis(1)));
        match self.port.read(buf) {
            Ok(0) => Err(DeviceError::Disconnected(self.name.clone())),
            Ok(n) => Ok(n),
            Err(e) if e.kind() == std::io::ErrorKind::TimedOut => Ok(0),
            Err(e) if e.kind() == std::io::ErrorKind::Interrupted => Ok(0),
            Err(e) => Err(self.io_error(e)),
        }
    }

    fn now(&self) -> f64 {
        self.start.elapsed().as_secs_f64()
    }

    fn name(&self) -> String {
        self.name.clone()
    }
}

/// A serial port the system knows, with what it says about itself.
#[derive(Clone, Debug, PartialEq, Eq)]
pub struct PortInfo {
    /// Device path.
    pub path: String,
    /// USB vendor id, when a USB device.
    pub vid: Option<u16>,
    /// USB product id.
    pub pid: Option<u16>,
    /// Manufacturer string.
    pub manufacturer: Option<String>,
    /// Product string.
    pub product: Option<String>,
    /// USB serial number.
    pub serial: Option<String>,
}

impl PortInfo {
    /// One line for `autopen ports`.
    pub fn describe(&self) -> String {
        let mut s = self.path.clone();
        if let (Some(v), Some(p)) = (self.vid, self.pid) {
            s.push_str(&format!("  USB {v:04x}:{p:04x}"));
            if let Some(name) = known_adapter(v, p) {
                s.push_str(&format!(" ({name})"));
            }
        }
        for t in [&self.manufacturer, &self.product, &self.serial]
            .into_iter()
            .flatten()
        {
            s.push_str(&format!("  {t}"));
        }
        s
    }
}

/// USB serial chips found on GRBL boards and pen plotters.
pub fn known_adapter(vid: u16, pid: u16) -> Option<&'static str> {
    Some(match (vid, pid) {
        (0x2341, _) | (0x2a03, _) => "Arduino",
        (0x1a86, 0x7523) | (0x1a86, 0x5523) => "CH340",
        (0x1a86, 0x55d4) => "CH9102",
        (0x0403, 0x6001) | (0x0403, 0x6015) => "FTDI",
        (0x10c4, 0xea60) => "CP210x",
        (0x0483, 0x5740) => "STM32 virtual COM",
        (0x067b, 0x2303) => "PL2303",
        (0x04d8, 0xfd92) => "EiBotBoard: AxiDraw, NextDraw, EggBot",
        _ => return None,
    })
}

/// The serial ports of the system.
pub fn list() -> Result<Vec<PortInfo>, DeviceError> {
    let ports = serialport::available_ports()
        .map_err(|e| DeviceError::NoPort(format!("cannot list serial ports: {e}")))?;
    Ok(ports
        .into_iter()
        .map(|p| {
            let mut info = PortInfo {
                path: p.port_name,
                vid: None,
                pid: None,
                manufacturer: None,
                product: None,
                serial: None,
            };
            if let serialport::SerialPortType::UsbPort(u) = p.port_type {
                info.vid = Some(u.vid);
                info.pid = Some(u.pid);
                info.manufacturer = u.manufacturer;
                info.product = u.product;
                info.serial = u.serial_number;
            }
            info
        })
        .collect())
}

/// Pick the plotter port among `ports`: the only USB serial port, or the only one with a
/// known adapter chip. `Err` lists the candidates when there are several or none.
pub fn choose(ports: &[PortInfo]) -> Result<String, Vec<PortInfo>> {
    let usb: Vec<&PortInfo> = ports.iter().filter(|p| p.vid.is_some()).collect();
    if usb.len() == 1 {
        return Ok(usb[0].path.clone());
    }
    let known: Vec<&&PortInfo> = usb
        .iter()
        .filter(|p| known_adapter(p.vid.unwrap_or(0), p.pid.unwrap_or(0)).is_some())
        .collect();
    if known.len() == 1 {
        return Ok(known[0].path.clone());
    }
    Err(if usb.is_empty() {
        ports.to_vec()
    } else {
        usb.into_iter().cloned().collect()
    })
}

#[cfg(test)]
mod tests {
    use super::*;

    fn p(path: &str, vid: Option<u16>, pid: Option<u16>) -> PortInfo {
        PortInfo {
            path: path.into(),
            vid,
            pid,
            manufacturer: None,
            product: None,
            serial: None,
        }
    }

    #[test]
    fn auto_picks_the_single_plausible_port() {
        let ports = vec![
            p("/dev/ttyS0", None, None),
            p("/dev/ttyUSB0", Some(0x1a86), Some(0x7523)),
        ];
        assert_eq!(choose(&ports).unwrap(), "/dev/ttyUSB0");
        let two = vec![
            p("/dev/ttyUSB0", Some(0x1a86), Some(0x7523)),
            p("/dev/ttyACM0", Some(0x1234), Some(0x1)),
        ];
        assert_eq!(choose(&two).unwrap(), "/dev/ttyUSB0");
        let ambiguous = vec![
            p("/dev/ttyUSB0", Some(0x1a86), Some(0x7523)),
            p("/dev/ttyUSB1", Some(0x0403), Some(0x6001)),
        ];
        assert_eq!(choose(&ambiguous).unwrap_err().len(), 2);
        assert!(choose(&[p("/dev/ttyS0", None, None)]).is_err());
        assert!(ports[1].describe().contains("1a86:7523 (CH340)"));
    }

    #[test]
    fn missing_port_is_a_one_line_error() {
        let e = SerialLink::open("/dev/autopen-no-such-port", 115200)
            .err()
            .unwrap();
        let s = e.to_string();
        assert!(
            s.starts_with("/dev/autopen-no-such-port: cannot open serial port"),
            "{s}"
        );
        assert!(!s.contains('\n'));
    }
}
