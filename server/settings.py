"""Service settings: `VLMPC_…` environment variables (nested with `__`) and an optional TOML file.

Sources, strongest first: keyword arguments, environment (`VLMPC_SERVER__PORT=9000`,
`VLMPC_RUNNER__BUDGET_S=60`, `VLMPC_TOKEN=…`), a `.env` file is not read, then the TOML file
named by `VLMPC_CONFIG` (default `./vlmpc.toml`, skipped when absent), then the defaults below.

Secrets (the API token, model API keys) are `SecretStr`: their repr is masked, so a settings
object can be logged. Reading settings opens nothing; `get_settings()` caches one instance.
"""

from __future__ import annotations

import os
from functools import lru_cache
from pathlib import Path
from typing import Literal

from pydantic import BaseModel, ConfigDict, Field, SecretStr
from pydantic_settings import (
    BaseSettings,
    PydanticBaseSettingsSource,
    SettingsConfigDict,
    TomlConfigSettingsSource,
)

from planner.clients.providers import PROVIDERS
from robot_driver.go1.settings import Go1Settings
from robot_driver.go2.settings import Go2Settings
from server.health.settings import HealthSettings

CONFIG_ENV = "VLMPC_CONFIG"
DEFAULT_CONFIG_FILE = "vlmpc.toml"


class ServerSettings(BaseModel):
    """Where the HTTP server listens and who may call it from a browser."""

    model_config = ConfigDict(extra="forbid")

    host: str = Field(default="127.0.0.1", description="Bind address; loopback unless you mean it.")
    port: int = Field(default=8000, ge=0, le=65535)
    cors_origins: list[str] = Field(
        default_factory=list, description="Origins allowed by CORS; empty means CORS is off."
    )
    web_dir: Path | None = Field(
        default=None,
        description="Folder of the dashboard's static files (default: the repo's web/).",
    )
    inject_token_for_loopback: bool = Field(
        default=True,
        description="Put the API token into index.html served to loopback clients only.",
    )
    max_body_bytes: int = Field(
        default=1 << 20, ge=1024, description="Larger request bodies are refused with 413."
    )
    max_export_bytes: int = Field(
        default=512 << 20,
        ge=1024,
        description="Larger episode exports (GET /api/episodes/{id}/export) are refused with 413.",
    )
    foxglove_port: int | None = Field(
        default=None,
        ge=0,
        le=65535,
        description="Port of the live Foxglove WebSocket view beside the service, on the same "
        "host (0: any free port); None: off.",
    )
    loop_rt_priority: int = Field(
        default=5,
        ge=0,
        le=99,
        description="SCHED_FIFO priority of `vlmpc serve`'s event loop thread where the OS "
        "grants it (0: normal scheduling): a stop is read at once however busy the machine; "
        "below the Go1 link's (go1.link_rt_priority, 10), so the link still comes first.",
    )


class RunnerSettings(BaseModel):
    """How episodes run."""

    model_config = ConfigDict(extra="forbid")

    budget_s: float = Field(
        default=100.0, gt=0, le=3600, description="Executed skill seconds (paper)."
    )
    max_sim_episodes: int = Field(
        default=4, ge=1, description="Simulated episodes at the same time."
    )
    live_fps: float = Field(
        default=5.0,
        ge=0,
        le=30,
        description="Live camera frames per second while a skill runs (0: off).",
    )
    max_consecutive_failures: int = Field(
        default=3,
        ge=1,
        description="Failed decisions in a row (model or parse) that end an episode.",
    )
    max_steps: int = Field(
        default=500, ge=1, description="Hard cap on steps (no-motion steps included)."
    )
    stop_timeout_s: float = Field(
        default=0.1, gt=0, description="How long stop() waits for the running step to unwind."
    )
    min_query_interval_s: float = Field(
        default=0.0,
        ge=0,
        description="Pause after each skill on a physical robot before the next query.",
    )
    subscriber_queue: int = Field(
        default=64,
        ge=4,
        description="Events buffered per watcher; a slow one loses frames beyond it.",
    )
    success: Literal["detector", "referee", "operator"] = Field(
        default="referee",
        description="Who ends a sim/emulator episode as a success: the goal detector, the "
        "world's referee (sim goal check, course emulator /referee) or the operator (the "
        "detector proposes). A real go1 episode is always operator.",
    )
    max_tokens: int | None = Field(
        default=None, ge=1, description="Per-episode cap on model tokens (prompt + completion)."
    )
    max_cost_usd: float | None = Field(
        default=None, gt=0, description="Per-episode cap on model cost in US dollars."
    )
    max_images_per_request: int | None = Field(
        default=None, ge=1, description="Images one model request may carry (history trimmed)."
    )
    keep_depth: Literal["auto", "always", "never"] = Field(
        default="auto",
        description=(
            "Store each step's depth (16-bit PNG, ~40-80 kB at 320x240) with its intrinsics; "
            "auto: in the sim and the emulator, not on a real go1."
        ),
    )

    def keeps_depth(self, backend: str) -> bool:
        if self.keep_depth == "auto":
            return backend != "go1"
        return self.keep_depth == "always"


class DefaultSettings(BaseModel):
    """What an episode uses when the request leaves a field out."""

    model_config = ConfigDict(extra="forbid")

    backend: str = "sim"
    course: str = "indoor-1"
    method: str | None = Field(
        default=None, description="Default method; None picks the offline planner if installed."
    )
    model: str | None = Field(default=None, description="Model spec, e.g. 'openai:gpt-4o'.")
    history: str = "full"
    skill_table: str = "paper"
    task: str = Field(default="the red chew toy", description="The goal object to reach.")


class ModelSettings(BaseModel):
    """Models offered in lists and the keys to reach them (never echoed anywhere)."""

    model_config = ConfigDict(extra="forbid")

    specs: list[str] = Field(
        default_factory=list, description="Model specs listed by GET /api/models."
    )
    openai_api_key: SecretStr | None = None
    anthropic_api_key: SecretStr | None = None
    openai_compat_api_key: SecretStr | None = None
    timeout_s: float = Field(default=60.0, gt=0, le=600, description="Per model call.")
    max_retries: int = Field(default=2, ge=0, le=10)
    examples_dir: Path | None = Field(
        default=None, description="Labelled in-context images for vlm-pc+ic."
    )
    random_magnitude: str = Field(
        default="uniform", description="random planner: uniform or a fixed magnitude."
    )
    price_table: Path | None = Field(
        default=None, description="TOML of model prices ($/M tokens) over the shipped ones."
    )
    reply_cache_dir: Path | None = Field(
        default=None, description="Reply cache folder (`vlmpc eval --record/--replay-replies`)."
    )
    reply_cache_mode: Literal["record", "replay"] | None = Field(
        default=None, description="record: call on a miss and store; replay: never call."
    )

    def api_key(self, provider: str) -> SecretStr | None:
        """The configured key of a provider (`planner.clients.providers`), if any."""
        known = PROVIDERS.get(provider)
        key = getattr(self, known.settings_field, None) if known else None
        return key if isinstance(key, SecretStr) else None

    def api_keys(self) -> list[SecretStr]:
        """Every configured provider key."""
        return [k for k in map(self.api_key, PROVIDERS) if k is not None]


class CameraSettings(BaseModel):
    """The head camera of the go1 and emulator backends."""

    model_config = ConfigDict(extra="forbid")

    kind: Literal["realsense", "opencv", "folder", "rgbd", "none"] = Field(
        default="realsense",
        description="realsense (D435), opencv (device/URL), folder replay, rgbd (HTTP RGB-D).",
    )
    source: str | None = Field(
        default=None,
        description="opencv: device index or URL; folder: path; realsense: serial; "
        "rgbd: the camera's base URL (colour, depth and intrinsics below it).",
    )
    emulator_url: str = Field(
        default="http://127.0.0.1:8090/stream.mjpg",
        description="The emulator backend's camera (the MJPEG stream `vlmpc go1 emulate` serves).",
    )
    max_frame_age_s: float = Field(
        default=0.5,
        gt=0,
        le=5,
        description="go1 and emulator: an observation older than this is refused (a frozen "
        "camera).",
    )
    max_depth_lag_s: float = Field(
        default=0.5,
        gt=0,
        le=5,
        description="rgbd and emulator: depth arriving later than this after its colour frame "
        "is refused (the camera counts as lost).",
    )
    emulator_depth: bool = Field(
        default=True,
        description="The emulator backend reads aligned depth and intrinsics next to the "
        "stream (as a D435 gives them); false: colour only.",
    )


class Go2EmulatorSettings(BaseModel):
    """Where the go2-emulator backend finds `vlmpc go2 emulate` (the Go2 driver's settings
    otherwise: `go2`)."""

    model_config = ConfigDict(extra="forbid")

    domain: int = Field(
        default=42, ge=0, le=232, description="The emulator's DDS domain (`--domain`), on lo."
    )
    referee_url: str = Field(
        default="http://127.0.0.1:8091/referee",
        description="The course emulator's referee (`--http-port`); never shown to a planner.",
    )
    videohub_fps: float = Field(
        default=15.0, gt=0, le=60, description="Most GetImageSample requests per second."
    )


class CourseSettings(BaseModel):
    """Course files offered besides the shipped ones (`server.courses`)."""

    model_config = ConfigDict(extra="forbid")

    folders: list[Path] | None = Field(
        default=None,
        description="Folders of course files (uploads go to the first); default DATA_DIR/courses.",
    )
    files: list[Path] = Field(
        default_factory=list, description="Single course files (the CLI adds the ones it is given)."
    )
    max_upload_bytes: int = Field(
        default=256 * 1024, ge=1024, description="Larger course uploads are refused with 413."
    )
    render_timeout_s: float = Field(
        default=30.0,
        gt=0,
        le=600,
        description="A map render running longer is stopped (its worker killed): 504.",
    )
    render_idle_s: float = Field(
        default=30.0,
        gt=0,
        le=3600,
        description="A map render worker idle this long exits, returning its memory.",
    )
    lookup_timeout_s: float = Field(
        default=10.0,
        gt=0,
        le=600,
        description="A course listing or lookup not done by then is a 503.",
    )


class McpSettings(BaseModel):
    """`vlmpc mcp` (stdio): the running service it drives over REST."""

    model_config = ConfigDict(extra="forbid")

    url: str = Field(default="http://127.0.0.1:8000", description="The vlmpc service's base URL.")
    token: SecretStr | None = Field(
        default=None,
        description="The service's API token; default: VLMPC_TOKEN, else DATA_DIR/token.",
    )
    timeout_s: float = Field(default=30.0, gt=0, le=600, description="Per REST call.")


class Settings(BaseSettings):
    """All settings of the service."""

    model_config = SettingsConfigDict(
        env_prefix="VLMPC_",
        env_nested_delimiter="__",
        extra="ignore",
        case_sensitive=False,
    )

    data_dir: Path = Field(
        default=Path("data"), description="Database, frames and token live here."
    )
    database_url: str | None = Field(
        default=None, description="SQLAlchemy async URL; default SQLite at DATA_DIR/vlmpc.db."
    )
    robots_file: Path | None = Field(
        default=None,
        description="TOML of named robots ([[robot]] name, kind, address, camera); default "
        "DATA_DIR/robots.toml when it exists.",
    )
    token: SecretStr | None = Field(
        default=None,
        description="API token; default: generated on first start into DATA_DIR/token.",
    )
    log_level: Literal["critical", "error", "warning", "info", "debug", "trace"] = Field(
        default="info", description="Log level of the service (and uvicorn)."
    )
    log_format: Literal["text", "json"] = Field(
        default="text", description="text, or json: one object per line with episode/step ids."
    )
    server: ServerSettings = ServerSettings()
    runner: RunnerSettings = RunnerSettings()
    defaults: DefaultSettings = DefaultSettings()
    models: ModelSettings = ModelSettings()
    go1: Go1Settings = Go1Settings()
    go2: Go2Settings = Go2Settings()
    go2_emulator: Go2EmulatorSettings = Go2EmulatorSettings()
    camera: CameraSettings = CameraSettings()
    health: HealthSettings = HealthSettings()
    courses: CourseSettings = CourseSettings()
    mcp: McpSettings = McpSettings()

    @classmethod
    def settings_customise_sources(
        cls,
        settings_cls: type[BaseSettings],
        init_settings: PydanticBaseSettingsSource,
        env_settings: PydanticBaseSettingsSource,
        dotenv_settings: PydanticBaseSettingsSource,
        file_secret_settings: PydanticBaseSettingsSource,
    ) -> tuple[PydanticBaseSettingsSource, ...]:
        toml_file = Path(os.environ.get(CONFIG_ENV, DEFAULT_CONFIG_FILE))
        sources: list[PydanticBaseSettingsSource] = [init_settings, env_settings]
        if toml_file.is_file():
            sources.append(TomlConfigSettingsSource(settings_cls, toml_file=toml_file))
        return tuple(sources)

    @property
    def resolved_database_url(self) -> str:
        if self.database_url:
            return self.database_url
        return f"sqlite+aiosqlite:///{(self.data_dir / 'vlmpc.db').resolve()}"

    @property
    def resolved_robots_file(self) -> Path | None:
        """The robots file to read: the one set (it must exist), else DATA_DIR/robots.toml
        if there is one."""
        if self.robots_file is not None:
            return self.robots_file
        default = self.data_dir / "robots.toml"
        return default if default.is_file() else None

    @property
    def uses_default_database(self) -> bool:
        return not self.database_url


@lru_cache(maxsize=1)
def get_settings() -> Settings:
    """The process-wide settings, read once."""
    return Settings()
