//! Command-line parsing (a handful of flags; no parser dependency needed).

use std::path::PathBuf;

/// Usage text.
pub const USAGE: &str = "usage: covray-cli render SCENE.json -o OUT.exr [options]

options:
  -o, --output PATH   multi-layer EXR to write (required)
  --spp N             samples per pixel (default: the scene's)
  --threads N         worker threads (default: all cores)
  --seed N            sampler seed (default: the scene's)
  --integrator NAME   pt, cpt, bdpt or auto (default: the scene's)
  --no-filter         point texture lookups (cpt still traces and reports footprints)
  --footprints PATH   also write a PNG of the beauty with predicted footprint ellipses
                      (2-sigma) on a 6x4 grid of probe pixels: yellow first hit, green
                      second vertex, magenta later
  --png PATH          also write an sRGB PNG preview of the beauty pass
  -q, --quiet         no progress or statistics
  -h, --help          this text
";

/// What to do.
pub enum Command {
    /// Print usage.
    Help,
    /// Render a scene.
    Render(RenderArgs),
}

/// Arguments of `render`.
pub struct RenderArgs {
    pub scene: PathBuf,
    pub output: PathBuf,
    pub spp: Option<u32>,
    pub threads: usize,
    pub seed: Option<u64>,
    pub png: Option<PathBuf>,
    pub quiet: bool,
    pub integrator: Option<covray_scene::IntegratorKind>,
    pub no_filter: bool,
    pub footprints: Option<PathBuf>,
}

fn number<T: std::str::FromStr>(flag: &str, v: Option<&String>) -> Result<T, String> {
    let v = v.ok_or_else(|| format!("{flag} needs a value"))?;
    v.parse().map_err(|_| format!("{flag}: `{v}` is not a valid number"))
}

/// Parses the arguments after the program name.
pub fn parse(argv: &[String]) -> Result<Command, String> {
    if argv.is_empty() || argv.iter().any(|a| a == "-h" || a == "--help") {
        return Ok(Command::Help);
    }
    if argv[0] != "render" {
        return Err(format!("unknown command `{}`", argv[0]));
    }
    let mut scene = None;
    let mut r = RenderArgs {
        scene: PathBuf::new(),
        output: PathBuf::new(),
        spp: None,
        threads: 0,
        seed: None,
        png: None,
        quiet: false,
        integrator: None,
        no_filter: false,
        footprints: None,
    };
    let mut output = None;
    let mut it = argv[1..].iter();
    while let Some(a) = it.next() {
        match a.as_str() {
            "-o" | "--output" => output = Some(PathBuf::from(it.next().ok_or("-o needs a path")?)),
            "--spp" => {
                let n: u32 = number(a, it.next())?;
                if n == 0 {
                    return Err("--spp must be at least 1".into());
                }
                r.spp = Some(n);
            }
            "--threads" => r.threads = number(a, it.next())?,
            "--seed" => r.seed = Some(number(a, it.next())?),
            "--png" => r.png = Some(PathBuf::from(it.next().ok_or("--png needs a path")?)),
            "-q" | "--quiet" => r.quiet = true,
            "--no-filter" => r.no_filter = true,
            "--footprints" => {
                r.footprints = Some(PathBuf::from(it.next().ok_or("--footprints needs a path")?))
            }
            "--integrator" => {
                use covray_scene::IntegratorKind as K;
                let v = it.next().ok_or("--integrator needs a name")?;
                r.integrator = Some(match v.as_str() {
                    "pt" => K::Pt,
                    "cpt" => K::Cpt,
                    "bdpt" => K::Bdpt,
                    "cbdpt" => K::Cbdpt,
                    "auto" => K::Auto,
                    o => return Err(format!("--integrator: `{o}` is not one of pt, cpt, bdpt, cbdpt, auto")),
                });
            }
            s if s.starts_with('-') => return Err(format!("unknown option `{s}`")),
            s if scene.is_none() => scene = Some(PathBuf::from(s)),
            s => return Err(format!("unexpected argument `{s}`")),
        }
    }
    r.scene = scene.ok_or("missing SCENE.json")?;
    r.output = output.ok_or("missing -o OUT.exr")?;
    Ok(Command::Render(r))
}
